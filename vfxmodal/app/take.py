"""A take recorded in the viewer, as a shot file that ``vfxmodal render`` reproduces, and back.

A take is what the page's simulation applied, frame by frame (its step is one shot frame):

- ``{"kind": "pull", "point": [x, y], "at": F0, "release": F1, "maximize": "displacement",
  "direction": {F: [dx, dy], ...}, "strength": {F: px, ...}}`` — held from F0 until F1, the point
  displaced by ``strength`` px along ``direction`` at every frame in between, then let go;
- ``{"kind": "impulse", "point": [x, y], "at": F, "direction": [dx, dy], "strength": px_per_s}``.

Frames count from 0 (the take's first step); the shot's frames are ``FIRST + frame``. Each becomes a
``force_track`` node whose keyframes (``constant``, one per frame the value changes) are exactly the
values the page used, so the batch simulation (:func:`vfxmodal.math.simulate.run`) steps through the
same states as the page.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import yaml

from vfxmodal.errors import ParameterError

#: the first shot frame of a take
FIRST = 1001
#: longest take, frames
MAX_FRAMES = 100_000
MAX_SOURCES = 1000


@dataclass
class TakeContext:
    """What a take's shot needs besides the take: the plate, the mode file and the simulation."""

    plate: str
    plate_fps: float
    modes: str
    fps: float
    rest_frame: int
    time_scale: float = 1.0
    dampings: list[float] | None = None


def _num(value, what: str, lo: float | None = None, hi: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ParameterError(f"{what}: expected a number, got {value!r}")
    if (lo is not None and value < lo) or (hi is not None and value > hi):
        raise ParameterError(f"{what}: {value!r} is outside {lo:g}..{hi:g}")
    return float(value)


def _frame(value, what: str, frames: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | float) or value != int(value):
        raise ParameterError(f"{what}: expected a frame number, got {value!r}")
    if not 0 <= value < frames:
        raise ParameterError(f"{what}: frame {value} is outside the take's frames 0-{frames - 1}")
    return int(value)


def _vec(value, what: str, nonzero: bool = False) -> list[float]:
    if not isinstance(value, list | tuple) or len(value) != 2:
        raise ParameterError(f"{what}: expected [x, y], got {value!r}")
    v = [_num(c, what, -1e6, 1e6) for c in value]
    if nonzero and v[0] == 0 and v[1] == 0:
        raise ParameterError(f"{what}: a direction cannot be zero")
    return v


def check_take(sources: list, frames: int, size: tuple[int, int]) -> list[dict]:
    """Validate a take from the page; returns it normalised (ints for frames, floats for values).

    Raises ParameterError naming the source and field at fault.
    """
    if isinstance(frames, bool) or not isinstance(frames, int) or not 1 <= frames <= MAX_FRAMES:
        raise ParameterError(f"frames: expected a count of frames 1-{MAX_FRAMES}, got {frames!r}")
    if not isinstance(sources, list) or len(sources) > MAX_SOURCES:
        raise ParameterError(f"sources: expected a list of at most {MAX_SOURCES} interactions")
    w, h = size
    out = []
    for i, src in enumerate(sources):
        where = f"sources[{i}]"
        if not isinstance(src, dict):
            raise ParameterError(f"{where}: expected an object, got {type(src).__name__}")
        kind = src.get("kind")
        point = _vec(src.get("point"), f"{where}.point")
        if not (0 <= point[0] <= w - 1 and 0 <= point[1] <= h - 1):
            raise ParameterError(f"{where}.point: ({point[0]:g}, {point[1]:g}) is outside the {w}x{h} frame")
        if kind == "impulse":
            out.append(
                {
                    "kind": "impulse",
                    "point": point,
                    "at": _frame(src.get("at"), f"{where}.at", frames),
                    "direction": _vec(src.get("direction"), f"{where}.direction", nonzero=True),
                    "strength": _num(src.get("strength"), f"{where}.strength", -1e9, 1e9),
                }
            )
        elif kind == "pull":
            at = _frame(src.get("at"), f"{where}.at", frames)
            release = src.get("release")
            release = None if release is None else _frame(release, f"{where}.release", frames + 1)
            if release is not None and release <= at:
                raise ParameterError(f"{where}.release: frame {release} is not after at ({at})")
            maximize = src.get("maximize", "displacement")
            if maximize not in ("displacement", "velocity"):
                raise ParameterError(f"{where}.maximize: expected displacement or velocity, got {maximize!r}")
            curves = {}
            for name, check in (("direction", lambda v, w_: _vec(v, w_, nonzero=True)), ("strength", None)):
                raw = src.get(name)
                if not isinstance(raw, dict) or not raw:
                    raise ParameterError(f"{where}.{name}: expected {{frame: value, ...}} with at least one frame")
                keys = {}
                for f, v in raw.items():
                    try:
                        fi = int(f)
                    except (TypeError, ValueError):
                        raise ParameterError(f"{where}.{name}: {f!r} is not a frame number") from None
                    fi = _frame(fi, f"{where}.{name}", frames)
                    keys[fi] = (
                        check(v, f"{where}.{name}[{fi}]") if check else _num(v, f"{where}.{name}[{fi}]", -1e6, 1e6)
                    )
                curves[name] = dict(sorted(keys.items()))
            out.append({"kind": "pull", "point": point, "at": at, "release": release, "maximize": maximize, **curves})
        else:
            raise ParameterError(f"{where}.kind: expected pull or impulse, got {kind!r}")
    return out


class _Flow(list):
    """A list written on one line."""


class _Dumper(yaml.SafeDumper):
    pass


_Dumper.add_representer(_Flow, lambda d, v: d.represent_sequence("tag:yaml.org,2002:seq", v, flow_style=True))


def _keys(curve: dict[int, object]) -> dict:
    """A {frame: value} map as ``constant`` keys, one where the value changes."""
    keys, last = [], object()
    for f, v in curve.items():
        if v != last:
            keys.append(_Flow([FIRST + f, v, "constant"]))
            last = v
    return {"keys": keys}


def _rel(path: str, folder: Path) -> str:
    try:
        return os.path.relpath(path, folder)
    except ValueError:  # another drive
        return os.path.abspath(path)


def take_shot(sources: list[dict], frames: int, ctx: TakeContext, path: str | os.PathLike, name: str) -> str:
    """The shot file (YAML text) of a checked take; paths relative to ``path``'s folder."""
    folder = Path(path).resolve().parent
    nodes: dict = {
        "plate": {"op": "read", "params": {"path": _rel(ctx.plate, folder), "fps": ctx.plate_fps}},
        "modes": {"op": "modes", "params": {"path": _rel(ctx.modes, folder)}},
    }
    forces = []
    for i, src in enumerate(sources):
        node = f"{src['kind']}_{i + 1}"
        forces.append(node)
        p = {"kind": src["kind"], "point": src["point"]}
        if src["kind"] == "impulse":
            p.update(direction=src["direction"], strength=src["strength"], at=FIRST + src["at"])
        else:
            p.update(direction=_keys(src["direction"]), strength=_keys(src["strength"]), at=FIRST + src["at"])
            if src["release"] is not None:
                p["release"] = FIRST + src["release"]
            if src["maximize"] != "displacement":
                p["maximize"] = src["maximize"]
        nodes[node] = {"op": "force_track", "params": p}
    sim: dict = {"op": "simulate", "inputs": {"modes": "modes", "forces": forces}}
    params: dict = {}
    if ctx.time_scale != 1:
        params["time_scale"] = ctx.time_scale
    if ctx.dampings is not None:
        params["damping"] = [float(d) for d in ctx.dampings]
    if params:
        sim["params"] = params
    nodes["sim"] = sim
    nodes["warp"] = {
        "op": "warp",
        "inputs": {"image": "plate", "modes": "modes", "state": "sim"},
        "params": {"rest_plate_frame": ctx.rest_frame, "background": "rest"},  # what the page shows
    }
    nodes["fill"] = {"op": "inpaint", "inputs": {"image": "warp"}}
    nodes["out"] = {"op": "write", "inputs": {"image": "fill"}, "params": {"path": f"render/{name}/{name}.####.exr"}}
    doc = {
        "vfxmodal": 1,
        "shot": name,
        "frames": f"{FIRST}-{FIRST + frames - 1}",
        "fps": ctx.fps,
        "nodes": nodes,
    }
    head = (
        f"# A take recorded in `vfxmodal view`: {len(sources)} interaction(s), {frames} frames at {ctx.fps:g} fps.\n"
        "# `vfxmodal render` of this file reproduces what the page showed.\n"
    )
    return head + yaml.dump(doc, Dumper=_Dumper, sort_keys=False, default_flow_style=None, width=120)


def read_take(text: str) -> tuple[list[dict], int, dict]:
    """The take (sources, frame count, simulation settings) back from a take's shot file text."""
    try:
        doc = yaml.safe_load(text)
        first, last = (int(v) for v in str(doc["frames"]).split("-"))
        nodes = doc["nodes"]
        sim = next(n for n in nodes.values() if n.get("op") == "simulate")
    except Exception:
        raise ParameterError("not a take written by vfxmodal view (frames, nodes and a simulate node)") from None
    frames = last - first + 1
    sources = []
    for name in sim.get("inputs", {}).get("forces", []):
        p = nodes[name]["params"]
        src = {"kind": p["kind"], "point": p["point"], "at": p["at"] - first}
        if p["kind"] == "impulse":
            src.update(direction=p["direction"], strength=p["strength"])
        else:
            src["release"] = p["release"] - first if p.get("release") is not None else None
            src["maximize"] = p.get("maximize", "displacement")
            stop = p["release"] if p.get("release") is not None else last + 1  # held values: until release
            for curve in ("direction", "strength"):
                keys = p[curve]["keys"]
                values = {}
                for j, (f, v, *_rest) in enumerate(keys):
                    end = keys[j + 1][0] if j + 1 < len(keys) else stop
                    for g in range(int(f), int(end)):
                        values[g - first] = v
                src[curve] = values
        sources.append(src)
    settings = {k: v for k, v in (sim.get("params") or {}).items() if k in ("time_scale", "damping")}
    settings["fps"] = doc.get("fps")
    return check_take(sources, frames, (10**9, 10**9)), frames, settings


def set_selector_freqs(shot_path: str | os.PathLike, node: str, frequencies: list[float]) -> None:
    """Write the selection into a shot's selector node, keeping the file's comments and layout.

    ``freqs`` becomes the list of frequencies; ``fmin``/``fmax``/``count`` (which pick automatically)
    are removed. The file is replaced atomically.
    """
    from ruamel.yaml import YAML

    from vfxmodal.io.atomic import atomic_write

    ry = YAML()
    ry.preserve_quotes = True
    path = Path(shot_path)
    doc = ry.load(path.read_text())
    params = doc["nodes"][node].get("params")
    if params is None:
        doc["nodes"][node]["params"] = params = {}
    for key in ("fmin", "fmax", "count"):
        params.pop(key, None)
    params["freqs"] = ",".join(f"{f:.6g}" for f in sorted(frequencies))
    with atomic_write(path) as tmp, open(tmp, "w") as fh:
        ry.dump(doc, fh)
