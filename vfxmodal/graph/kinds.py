"""The kinds of value that travel between nodes: one registry.

A node declares the kind of each input and of its output by name (``image``, ``modes``, ...).
:data:`KINDS` maps each name to the Python type(s) a value of that kind is; the engine checks
every node's output against its declared kind, and the shot loader checks every connection.
A plugin that needs a kind of its own registers it with :func:`register`.

The value types are defined in :mod:`vfxmodal.values` (plain dataclasses of arrays and numbers, so
that the disk cache can store them as data, never as pickles), the plate handle
:class:`~vfxmodal.io.plate.Clip` in :mod:`vfxmodal.io.plate`; the two that only the graph uses — how
a flow is to be measured and a frame to write — are here. The names are re-exported, so that a
plugin can take them all from here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from vfxmodal.io.exr import write_exr
from vfxmodal.io.plate import Clip
from vfxmodal.values import ForceSource, Image, Mode, ModeBank, ModeSet, Track, Trajectory

__all__ = [
    "KINDS",
    "Clip",
    "FlowSpec",
    "ForceSource",
    "Image",
    "Kind",
    "Mode",
    "ModeBank",
    "ModeSet",
    "Track",
    "Trajectory",
    "WriteJob",
    "check",
    "register",
]


@dataclass
class FlowSpec:
    """How a plate's displacements are to be measured (the flow node's output; mode_bank does it)."""

    clip: Clip
    method: str
    sigma: float
    frame_range: str | None
    mask: str | None
    levels: int | None


@dataclass
class WriteJob:
    """One frame to write: the render loop runs these, possibly in parallel."""

    path: str
    channels: dict
    header: dict
    compression: str

    def run(self) -> str:
        write_exr(self.path, self.channels, self.header, self.compression)
        return self.path


@dataclass(frozen=True)
class Kind:
    """A kind of value: its name, the type(s) a value must be, and what it is."""

    name: str
    types: tuple[type, ...]
    doc: str
    #: a list of values of ``types`` is also accepted (force sources)
    many: bool = False

    def accepts(self, value: Any) -> bool:
        if isinstance(value, self.types):
            return True
        return self.many and isinstance(value, list) and all(isinstance(v, self.types) for v in value)

    def describe(self) -> str:
        names = " or ".join(t.__name__ for t in self.types)
        return f"{names} (or a list of them)" if self.many else names


KINDS: dict[str, Kind] = {}


def register(name: str, types: type | tuple[type, ...], doc: str, many: bool = False) -> Kind:
    """Declare a kind (a plugin's own); re-registering a name with other types is an error."""
    types = types if isinstance(types, tuple) else (types,)
    kind = Kind(name, types, doc, many)
    old = KINDS.get(name)
    if old is not None and old.types != kind.types:
        raise ValueError(f"kind {name!r} is already registered for {old.describe()}")
    KINDS[name] = kind
    return kind


def check(kind: str, value: Any) -> str | None:
    """None if ``value`` is of ``kind``, else a sentence saying what was expected and what came."""
    k = KINDS.get(kind)
    if k is None:
        return f"declares output kind {kind!r}, which is not registered (known: {', '.join(sorted(KINDS))})"
    if k.accepts(value):
        return None
    return f"returned {type(value).__name__}, but its output kind {kind!r} is {k.describe()}"


register("clip", Clip, "a plate that nodes pull frames from")
register("flow", FlowSpec, "how displacements are measured on a plate")
register("bank", ModeBank, "the filtered displacements and their spectra (candidate modes)")
register("modes", ModeSet, "an image-space modal basis")
register("forces", ForceSource, "forces, impulses or pulls on the object", many=True)
register("state", Trajectory, "simulated modal coordinates over the shot's frames")
register("track", Track, "points tracked through the shot")
register("image", Image, "a frame: premultiplied scene-linear RGBA and data layers")
register("write", WriteJob, "a frame to write to disk")
