"""Keyframe curves: per-key interpolation (constant, linear, smooth, bezier) with extrapolation.

In a shot file a keyframeable parameter is either a plain value (constant over the shot) or::

    strength: {keys: [[1001, 0], [1010, 2.5, smooth], [1020, 0, bezier, 0.0]], extrapolate: hold}

Each key is ``[frame, value, interpolation, slope]``; the interpolation applies to the segment that
starts at that key (default linear); ``slope`` (value per frame) is the tangent of a bezier key
(default: the Catmull-Rom slope). Values may be numbers or equal-length lists (points, vectors).
``extrapolate`` is ``hold`` (default), ``linear`` or ``cycle``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vfxmodal.errors import ParameterError

INTERPOLATIONS = ("constant", "linear", "smooth", "bezier")
EXTRAPOLATIONS = ("hold", "linear", "cycle")


@dataclass(frozen=True)
class Key:
    frame: float
    value: np.ndarray
    interp: str = "linear"
    slope: np.ndarray | None = None


class Curve:
    """A piecewise curve of scalar or vector values over frames."""

    def __init__(self, keys: list[Key], extrapolate: str = "hold") -> None:
        if not keys:
            raise ParameterError("a curve needs at least one key")
        if extrapolate not in EXTRAPOLATIONS:
            raise ParameterError(f"extrapolate: expected one of {', '.join(EXTRAPOLATIONS)}, got {extrapolate!r}")
        self.keys = sorted(keys, key=lambda k: k.frame)
        frames = [k.frame for k in self.keys]
        if len(set(frames)) != len(frames):
            raise ParameterError(f"two keys on the same frame in {frames}")
        shapes = {k.value.shape for k in self.keys}
        if len(shapes) != 1:
            raise ParameterError("all keys of a curve must have values of the same size")
        self.extrapolate = extrapolate

    @classmethod
    def constant(cls, value) -> Curve:
        return cls([Key(0.0, np.asarray(value, float))])

    @classmethod
    def parse(cls, spec) -> Curve:
        """Build a curve from a shot-file value (a constant or a ``{keys: ..., extrapolate: ...}`` map)."""
        if not isinstance(spec, dict):
            return cls.constant(_number(spec))
        unknown = set(spec) - {"keys", "extrapolate"}
        if unknown:
            raise ParameterError(f"unknown curve field(s) {', '.join(sorted(unknown))}; expected keys, extrapolate")
        raw = spec.get("keys")
        if not isinstance(raw, list) or not raw:
            raise ParameterError("expected 'keys: [[frame, value, interpolation], ...]'")
        keys = []
        for k in raw:
            if not isinstance(k, list | tuple) or not 2 <= len(k) <= 4:
                raise ParameterError(f"a key is [frame, value, interpolation, slope]; got {k!r}")
            interp = k[2] if len(k) > 2 else "linear"
            if interp not in INTERPOLATIONS:
                raise ParameterError(f"interpolation: expected one of {', '.join(INTERPOLATIONS)}, got {interp!r}")
            slope = np.asarray(_number(k[3]), float) if len(k) > 3 else None
            keys.append(Key(float(_number(k[0])), np.asarray(_number(k[1]), float), interp, slope))
        return cls(keys, spec.get("extrapolate", "hold"))

    def to_json(self) -> dict:
        return {
            "keys": [
                [k.frame, k.value.tolist(), k.interp, None if k.slope is None else k.slope.tolist()] for k in self.keys
            ],
            "extrapolate": self.extrapolate,
        }

    @property
    def is_constant(self) -> bool:
        return len(self.keys) == 1

    def _slope(self, i: int) -> np.ndarray:
        k = self.keys
        if k[i].slope is not None:
            return k[i].slope
        if len(k) == 1:
            return np.zeros_like(k[0].value)
        a, b = k[max(i - 1, 0)], k[min(i + 1, len(k) - 1)]
        return (b.value - a.value) / (b.frame - a.frame)

    def __call__(self, frame: float) -> np.ndarray | float:
        """Value at a (possibly fractional) frame; a float for scalar curves."""
        v = self._eval(float(frame))
        return float(v) if v.ndim == 0 else v

    def _eval(self, f: float) -> np.ndarray:
        k = self.keys
        first, last = k[0], k[-1]
        if len(k) == 1:
            return first.value
        span = last.frame - first.frame
        if f < first.frame or f > last.frame:
            if self.extrapolate == "cycle":
                f = first.frame + (f - first.frame) % span
            elif self.extrapolate == "linear":
                end, i = (first, 0) if f < first.frame else (last, len(k) - 1)
                return end.value + self._slope(i) * (f - end.frame)
            else:
                return first.value if f < first.frame else last.value
        i = int(np.searchsorted([x.frame for x in k], f, side="right") - 1)
        i = min(max(i, 0), len(k) - 2)
        a, b = k[i], k[i + 1]
        t = (f - a.frame) / (b.frame - a.frame)
        if a.interp == "constant":
            return a.value if f < b.frame else b.value
        if a.interp == "linear":
            return a.value + (b.value - a.value) * t
        # smooth (Catmull-Rom slopes) and bezier (given slopes): cubic Hermite
        m0, m1 = self._slope(i) * (b.frame - a.frame), self._slope(i + 1) * (b.frame - a.frame)
        if a.interp == "smooth":
            m0 = self._catmull(i) * (b.frame - a.frame)
            m1 = self._catmull(i + 1) * (b.frame - a.frame)
        h00, h10, h01, h11 = 2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t, -2 * t**3 + 3 * t**2, t**3 - t**2
        return h00 * a.value + h10 * m0 + h01 * b.value + h11 * m1

    def _catmull(self, i: int) -> np.ndarray:
        k = self.keys
        a, b = k[max(i - 1, 0)], k[min(i + 1, len(k) - 1)]
        return (b.value - a.value) / (b.frame - a.frame)


def _number(v):
    def ok(x) -> bool:
        return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x) and abs(x) < 1e12

    if isinstance(v, list | tuple):
        if not v or not all(ok(x) for x in v):
            raise ParameterError(f"expected a list of finite numbers, got {v!r}")
        return [float(x) for x in v]
    if not ok(v):
        raise ParameterError(f"expected a finite number or a list of numbers, got {v!r}")
    return float(v)
