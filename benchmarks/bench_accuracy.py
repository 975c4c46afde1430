"""Accuracy over a family of randomised scenes: ``python benchmarks/bench_accuracy.py [--scenes 100]``.

Each scene is drawn from :func:`vfxmodal.scene_family.draw_scene` with its own seed (the run's
first seed is drawn at random and printed; ``--seed`` repeats a run, ``--only`` one scene), encoded as
H.264, analysed as a user runs ``vfxmodal modes --count 10`` (with the scene's masks, if any), and
scored against its truth. The summary prints recall and precision (true modes of at least 0.1 px),
the frequency error (median, 90th percentile; % and bins) beside the oracle's (the same pole fit on
the coordinate the true shapes give from the measured motion), MAC, the energy off the objects,
how often the damping bound contains the truth, the modes reported in still scenes, and the seeds
of the worst five scenes. ``--json`` keeps every scene's record.
"""

from __future__ import annotations

import argparse
import json
import logging
import secrets
import sys
import tempfile
import time

import numpy as np

from vfxmodal.scene_family import badness, draw_scene, recall_by, run_scene, summarise


def line(r: dict) -> str:
    found = " ".join(
        f"{f['frequency']:.4g}"
        + ("~" if f.get("kind") == "operating" else "")
        + (f"({f['error_pct']:+.2f}%,MAC {f['mac']:.2f})" if f["true"] is not None else "(extra)")
        for f in r["found"]
    )
    missed = " ".join(
        f"{t['frequency']:.4g}@{t['amplitude']:.2g}px" for t in r["true"] if t["counted"] and t["found"] is None
    )
    return f"seed {r['seed']}: tp {r['tp']} fn {r['fn']} fp {r['fp']} | found {found or '-'} | missed {missed or '-'}"


def print_summary(results: list[dict]) -> dict:
    s = summarise(results)
    print(f"\n{s['scenes']} scenes, {s['modes']} true modes of >= 0.1 px")
    print(f"  recall {s['recall']:.3f}   precision {s['precision']:.3f}   modes in still scenes {s['still_modes']}")
    print(f"  recall with the mode's own shape (MAC >= 0.5) {s['recall_shaped']:.3f}")
    e, b = s["frequency_error_pct"], s["frequency_error_bins"]
    print(f"  |frequency error| median {e[0]:.3f} %  p90 {e[1]:.3f} %   ({b[0]:.3f} / {b[1]:.3f} bins)")
    print(f"  oracle's |frequency error| median {s['oracle_error_pct']:.3f} %")
    print(f"  MAC median {s['mac'][0]:.3f}  p10 {s['mac'][1]:.3f}")
    print(f"  energy off the objects median {100 * s['off_object'][0]:.2f} %  p90 {100 * s['off_object'][1]:.2f} %")
    print(f"  damping within its reported bounds {100 * s['damping_contained']:.0f} %")
    op = s["operating"]
    print(
        f"  machines (operating shapes): {op['found']} of {op['machines']} found, {op['told_operating']} of them "
        f"as operating; bar modes reported as operating {op['modes_told_operating']}"
    )
    for name, bands in recall_by(results).items():
        print(f"  recall by {name}: " + ", ".join(f"{b} {r:.2f} ({n})" for b, r, n in bands))
    for rule, (real, other) in sorted(s["rules"].items()):
        print(f"  dropped as '{rule}': {real} true modes, {other} others")
    worst = sorted(results, key=badness, reverse=True)[:5]
    print("  worst five: " + ", ".join(str(r["seed"]) for r in worst))
    for r in worst:
        print(f"    {r['description']}\n      {line(r)}")
    return s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=int, default=100)
    ap.add_argument("--seed", type=int, help="first seed (default: drawn at random)")
    ap.add_argument("--only", type=int, nargs="*", help="just these seeds")
    ap.add_argument("--fast", action="store_true", help="the suite's smaller, shorter scenes")
    ap.add_argument("--json", help="write every scene's record here")
    ap.add_argument("-v", "--verbose", action="store_true", help="the analysis's log")
    args = ap.parse_args()
    logging.basicConfig(level=logging.INFO if args.verbose else logging.ERROR, format="  %(message)s")
    first = args.seed if args.seed is not None else secrets.randbelow(10**6)
    seeds = args.only or list(range(first, first + args.scenes))
    print(f"seeds {seeds[0]}..{seeds[-1]} ({'fast' if args.fast else 'full'} scenes)", flush=True)
    results = []
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as folder:
        for seed in seeds:
            drawn = draw_scene(seed, fast=args.fast)
            t = time.perf_counter()
            r = run_scene(drawn, folder)
            print(f"{line(r)}  [{time.perf_counter() - t:.1f} s]", flush=True)
            results.append(r)
    print(f"\n{time.perf_counter() - t0:.0f} s in all")
    s = print_summary(results)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"summary": s, "scenes": results}, fh, indent=1, default=float)
    sys.exit(0)


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
