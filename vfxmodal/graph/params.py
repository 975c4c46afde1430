"""Node parameters: a type, a default, units, and the constraints a value must meet.

A :class:`Param` checks a shot-file value as it is read (type, range, non-zero, a validator); what
depends on other parameters or on the inputs (a damping list as long as the mode count, a
frequency below Nyquist) is checked by the node type's ``check`` during validation
(:func:`vfxmodal.graph.engine.validate`). Both run before any heavy computation, in ``vfxmodal validate``
as in ``render``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from vfxmodal.errors import ParameterError
from vfxmodal.math.curves import Curve

REQUIRED = object()


@dataclass(frozen=True)
class Param:
    """A typed node parameter.

    ``type`` is one of float, int, bool, str, path (resolved against the shot file), choice (one of
    ``choices``), vec2 ([x, y]), points (a list of [x, y]), floats (a number, or a list of numbers:
    one per mode), frames (a frame number or list of frame numbers) and frequencies (Hz and ranges:
    ``64``, ``[64, 128]``, ``'72-92'``, kept as the string ``--freqs`` takes). ``keyframe`` params also
    accept a curve (of numbers; of [x, y] for vec2; of either for floats).

    ``space`` marks a position ("point") or a direction ("direction") in plate pixels: a shot in
    ``coordinates: nuke`` gives them bottom-left, y up, pixel centres at .5, and they are converted
    to vfxmodal's image coordinates (top-left, y down, integer centres) once, at load.

    Constraints: ``min`` / ``max`` bound every number of the value (each key of a curve, each entry of
    a list; ``min`` is exclusive when ``above`` is true); ``nonzero`` refuses a zero vector; ``check``
    is a validator returning a sentence on what is wrong (or None); a ``path`` that the node reads
    must exist, one it ``writes`` must have a folder that can be made.
    """

    type: str
    default: Any = REQUIRED
    doc: str = ""
    units: str = ""
    keyframe: bool = False
    choices: tuple = ()
    #: a path the node writes (not fingerprinted: its contents are the node's result, not its input)
    writes: bool = False
    min: float | None = None
    max: float | None = None
    above: bool = False
    nonzero: bool = False
    check: Callable[[Any], str | None] | None = None
    #: "point" (a position in plate pixels) or "direction": converted from the shot's ``coordinates``
    space: str = ""

    def __post_init__(self) -> None:
        if self.type not in CONVERTERS:
            raise ValueError(f"unknown parameter type {self.type!r} (known: {', '.join(PARAM_TYPES)})")

    def coerce(self, value: Any) -> Any:
        """Check and convert a shot-file value; raises ParameterError with what was expected."""
        if value is None and self.default is None:
            return None
        if self.keyframe and isinstance(value, dict):
            curve = Curve.parse(value)
            size = curve.keys[0].value.size if curve.keys[0].value.ndim else 0
            if self.type == "vec2" and size != 2:
                raise ParameterError("expected keys with [x, y] values")
            if self.type not in ("vec2", "floats") and size:
                raise ParameterError("expected keys with numbers")
            for key in curve.keys:
                self._constrain(key.value.tolist(), f"the key at frame {key.frame:g}: ")
            return curve
        out = self._convert(value)
        self._constrain(out)
        return out

    def _convert(self, value: Any) -> Any:
        return CONVERTERS[self.type](self, value)

    def _constrain(self, value: Any, where: str = "") -> None:
        numbers = [float(v) for v in np.ravel(np.asarray(value, dtype=object)) if _is_num(v)]
        if self.type in ("float", "int", "floats", "vec2", "points") and numbers:
            lo, hi = self.min, self.max
            if lo is not None and any((v <= lo) if self.above else (v < lo) for v in numbers):
                bad = next(v for v in numbers if (v <= lo if self.above else v < lo))
                raise ParameterError(f"{where}expected {'>' if self.above else '>='} {lo:g}, got {bad:g}")
            if hi is not None and any(v > hi for v in numbers):
                raise ParameterError(f"{where}expected <= {hi:g}, got {next(v for v in numbers if v > hi):g}")
        if self.nonzero and self.type == "vec2" and numbers and np.hypot(*numbers[:2]) < 1e-12:
            raise ParameterError(f"{where}a direction must not be zero, got {value!r}")
        if self.check is not None:
            problem = self.check(value)
            if problem:
                raise ParameterError(f"{where}{problem}")

    def describe(self) -> str:
        """The constraints in words, for ``vfxmodal nodes``."""
        parts = []
        if self.min is not None:
            parts.append(f"{'>' if self.above else '>='} {self.min:g}")
        if self.max is not None:
            parts.append(f"<= {self.max:g}")
        if self.nonzero:
            parts.append("not zero")
        return ", ".join(parts)


#: the largest magnitude a number may have (frame numbers, pixels, Hz: far beyond any real use)
LARGEST = 1e12


def _is_num(v: Any) -> bool:
    """A finite int or float (not a bool), of a magnitude below :data:`LARGEST`."""
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) and abs(v) < LARGEST


# --- converters: one per parameter type, from a shot file's (YAML) value to the node's value -----


def _number(p: Param, value: Any) -> float | int:
    integer = p.type == "int"
    if not _is_num(value):
        raise ParameterError(f"expected {'an integer' if integer else 'a number'}, got {value!r}")
    if integer and float(value) != int(value):
        raise ParameterError(f"expected an integer, got {value!r}")
    return int(value) if integer else float(value)


def _bool(p: Param, value: Any) -> bool:
    if not isinstance(value, bool):
        raise ParameterError(f"expected true or false, got {value!r}")
    return value


def _text(p: Param, value: Any) -> str:
    if not isinstance(value, str) or not value or "\0" in value:
        raise ParameterError(f"expected a {'path' if p.type == 'path' else 'string'}, got {value!r}")
    return value


def _choice(p: Param, value: Any) -> Any:
    if not isinstance(value, str | int | float) or value not in p.choices:
        raise ParameterError(f"expected one of {', '.join(map(str, p.choices))}, got {value!r}")
    return value


def _vec2(p: Param, value: Any) -> list[float]:
    if not (isinstance(value, list | tuple) and len(value) == 2 and all(_is_num(v) for v in value)):
        raise ParameterError(f"expected [x, y], got {value!r}")
    return [float(v) for v in value]


def _points(p: Param, value: Any) -> list[list[float]]:
    ok = (
        isinstance(value, list)
        and value
        and all(isinstance(q, list | tuple) and len(q) == 2 and all(_is_num(v) for v in q) for q in value)
    )
    if not ok:
        raise ParameterError(f"expected a list of [x, y] points, got {value!r}")
    return [[float(v) for v in q] for q in value]


def _floats(p: Param, value: Any) -> float | list[float]:
    if _is_num(value):
        return float(value)
    if isinstance(value, list) and value and all(_is_num(v) for v in value):
        return [float(v) for v in value]
    raise ParameterError(f"expected a number or a list of numbers, got {value!r}")


def _frequencies(p: Param, value: Any) -> str:
    # '64,128' or '72-92' as in --freqs, or YAML's own numbers: 600, [64, 128], [64, '72-92']
    vals = value if isinstance(value, list) else [value]
    ok = vals and all((_is_num(v) or (isinstance(v, str) and v.strip())) for v in vals)
    if not ok:
        raise ParameterError(f"expected frequencies like 64, [64, 128] or '72-92', got {value!r}")
    return ",".join(f"{v:g}" if _is_num(v) else v.strip() for v in vals)


def _frames(p: Param, value: Any) -> list[int]:
    vals = value if isinstance(value, list) else [value]
    if not vals or not all(isinstance(v, int) and _is_num(v) for v in vals):
        raise ParameterError(f"expected a frame number or a list of them, got {value!r}")
    return list(vals)


#: parameter type → converter (raises ParameterError saying what was expected)
CONVERTERS: dict[str, Callable[[Param, Any], Any]] = {
    "float": _number,
    "int": _number,
    "bool": _bool,
    "str": _text,
    "path": _text,
    "choice": _choice,
    "vec2": _vec2,
    "points": _points,
    "floats": _floats,
    "frames": _frames,
    "frequencies": _frequencies,
}
PARAM_TYPES = tuple(CONVERTERS)


@dataclass(frozen=True)
class Input:
    """A named input: the kind of value it takes (``image``, ``modes``, ``state``, ...)."""

    kind: str
    doc: str = ""
    optional: bool = False
    many: bool = False


ENABLED = Param("bool", True, "when false the node passes its first input through")
