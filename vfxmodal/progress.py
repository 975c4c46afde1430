"""Progress lines for long work, through the ``vfxmodal`` logger (the CLI sends them to stderr)."""

from __future__ import annotations

import logging
import time

log = logging.getLogger("vfxmodal")


class Progress:
    """Log ``label: i/n frames (rate, eta)`` about every ``every`` seconds and at the end."""

    def __init__(self, label: str, total: int, every: float = 2.0) -> None:
        self.label, self.total, self.every = label, total, every
        self.start = self._last = time.perf_counter()
        self.done = 0

    def step(self, n: int = 1) -> None:
        self.done += n
        now = time.perf_counter()
        if self.done >= self.total or now - self._last >= self.every:
            self._last = now
            rate = self.done / max(now - self.start, 1e-9)
            eta = (self.total - self.done) / rate if rate > 0 else float("inf")
            tail = f"{now - self.start:.1f} s" if self.done >= self.total else f"eta {eta:.0f} s"
            log.info("%s: %d/%d frames (%.0f frames/s, %s)", self.label, self.done, self.total, rate, tail)
