"""Fuzzing at scale: ``python benchmarks/bench_fuzz.py [EXAMPLES]``.

Runs the property-based tests of ``tests/test_fuzz.py`` (shot files, frame ranges) with EXAMPLES
generated cases each (default 6000, so 12,000 in all), then prints how many ran, how many ended in a
traceback (must be 0: pytest fails otherwise), and the slowest case and largest allocation peak.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    examples = int(sys.argv[1]) if len(sys.argv) > 1 else 6000
    with tempfile.TemporaryDirectory() as tmp:
        report = Path(tmp) / "cases.jsonl"
        env = dict(os.environ, VFXMODAL_FUZZ_EXAMPLES=str(examples), VFXMODAL_FUZZ_REPORT=str(report))
        start = time.perf_counter()
        run = subprocess.run(
            [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(ROOT / "tests" / "test_fuzz.py")],
            cwd=ROOT,
            env=env,
            capture_output=True,
            text=True,
        )
        wall = time.perf_counter() - start
        cases = [json.loads(line) for line in report.read_text().splitlines()] if report.exists() else []
    print(run.stdout.strip().splitlines()[-1] if run.stdout.strip() else run.stderr[-2000:])
    if cases:
        seconds = sorted(c[0] for c in cases)
        peaks = sorted(c[1] for c in cases)
        print(f"cases           {len(cases)} in {wall:.0f} s ({'0 tracebacks' if run.returncode == 0 else 'FAILED'})")
        print(f"time per case   median {1000 * seconds[len(seconds) // 2]:.1f} ms, max {1000 * seconds[-1]:.1f} ms")
        print(f"alloc peak      median {peaks[len(peaks) // 2] / 2**20:.2f} MB, max {peaks[-1] / 2**20:.2f} MB")
    return run.returncode


if __name__ == "__main__":
    sys.exit(main())
