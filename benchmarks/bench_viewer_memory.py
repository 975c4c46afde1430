"""The viewer's memory under a long session: ``python benchmarks/bench_viewer_memory.py [PLATE --fps F]``.

Opens a 640x420 plate (default: the real 64 Hz fork at 250 fps from ../shared/data/real), serves it,
and has 8 clients click the spectrum 50 times each (400 clicks at random frequencies, each click's
shape fetched as the page fetches it). Reports the server's RSS before and after, and the clicks that
failed (target: every click answered, growth <= 300 MB; before the bounded cache: 273 MB -> 2024 MB).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import threading
import time
import urllib.request
from pathlib import Path

import numpy as np
import psutil

from vfxmodal.app.viewer import open_session, serve

REAL = Path(__file__).resolve().parents[2] / "shared" / "data" / "real"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("plate", nargs="?", default=str(REAL / "tuningfork_64hz_250fps.mp4"))
    ap.add_argument("--fps", type=float, default=250.0)
    args = ap.parse_args()
    cache = tempfile.mkdtemp()
    t = time.perf_counter()
    session = open_session(args.plate, fps=args.fps, cache_dir=cache, output=str(Path(cache) / "m.exr"))
    print(f"analysis {time.perf_counter() - t:.1f} s, plate {session.size[0]}x{session.size[1]}")
    ready, box = threading.Event(), {}
    threading.Thread(
        target=serve,
        args=(session,),
        kwargs={"open_browser": False, "ready": lambda u: (box.update(url=u), ready.set())},
        daemon=True,
    ).start()
    ready.wait(30)
    url = box["url"]
    proc = psutil.Process()
    before = proc.memory_info().rss
    failed, nyq = [], args.fps / 2

    def client(seed: int) -> None:
        rng = np.random.default_rng(seed)
        for _ in range(50):
            f = float(rng.uniform(2.0, nyq - 1))
            try:
                with urllib.request.urlopen(f"{url}api/mode?frequency={f:.4f}") as r:
                    rec = json.loads(r.read())
                with urllib.request.urlopen(f"{url}api/shape/{rec['id']}") as r:
                    r.read()
            except Exception as exc:  # noqa: BLE001 - counted and reported
                failed.append(f"{f:.2f} Hz: {exc}")

    t = time.perf_counter()
    threads = [threading.Thread(target=client, args=(i,)) for i in range(8)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    after = proc.memory_info().rss
    print(
        f"400 clicks from 8 clients in {time.perf_counter() - t:.1f} s: RSS {before / 2**20:.0f} MB -> "
        f"{after / 2**20:.0f} MB (+{(after - before) / 2**20:.0f} MB; target <= 300), {len(failed)} failed"
    )
    for line in failed[:5]:
        print("  ", line)


if __name__ == "__main__":
    main()
