"""``vfxmodal view``: pick modes on the spectrum, poke the object in real time, record takes.

A local web app (aiohttp, the ``view`` extra): the server holds the analysis (the mode bank comes
from the same disk cache the shot graph uses) and answers with small JSON records and binary fields
(float16, never JSON lists); the page (``viewer_static/``, no build step, nothing fetched from the
internet) draws the spectrum, the shapes, and the warp in WebGL2.

It serves on 127.0.0.1 unless told otherwise, the package's own page and the session's API only:
the only files it reads or writes on request are under the session's folders (the input's and the
output's), and a path outside them is refused with 403.
"""

from __future__ import annotations

import asyncio
import json
import logging
import math
import os
import threading
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vfxmodal import __version__
from vfxmodal.allocator import release_freed_memory
from vfxmodal.errors import ParameterError, SelectionError, VfxmodalError
from vfxmodal.values import Mode, ModeBank, ModeSet

log = logging.getLogger("vfxmodal")
STATIC = Path(__file__).with_name("viewer_static")
#: how far (px) shapes are carried past the object's edge so that the page can invert the warp there
EXTEND_PX = 64
#: largest request body, bytes (a take of 100,000 frames of pull keys is ~10 MB)
MAX_BODY = 32 * 2**20


class RequestError(VfxmodalError):
    """A bad request: answered with its HTTP status and message."""

    def __init__(self, status: int, message: str, **extra) -> None:
        super().__init__(message)
        self.status = status
        #: more of the answer's JSON (e.g. ``confirm``: the files a save would overwrite)
        self.extra = extra


# --- the session: what the page looks at --------------------------------------------------------


@dataclass
class Candidate:
    id: int
    mode: Mode
    requested: str

    def record(self) -> dict:
        m = self.mode
        fin = lambda v: float(v) if np.isfinite(v) else None  # noqa: E731
        return {
            "id": self.id,
            "frequency": float(m.frequency),
            "damping": float(m.damping),
            "dampingResolved": bool(m.damping_resolved),
            "frequencyError": fin(m.frequency_error),
            "dampingError": fin(m.damping_error),
            "mpc": fin(m.mpc),
            "kind": m.kind,
            "snrDb": fin(m.snr_db),
            "amplitude": math.sqrt(max(float(m.power), 0.0)),
            "requested": self.requested,
            "object": int(m.object),
        }


#: bytes of clicked shapes a session keeps (the most recently used; older clicks are dropped) ...
CLICK_MEMORY = 64 * 2**20
#: ... but never fewer than this many of them
CLICKS_KEPT = 8


@dataclass
class Session:
    """One viewer session over a plate, a mode file or a shot.

    Attributes
    ----------
    source : Path
        What was opened.
    kind : {"plate", "modes", "shot"}
    roots : list of Path
        Folders the server may read or write on request.
    rest : ndarray of float32, shape (H, W, 3)
        The rest frame, display-encoded in [0, 1], at the modes' resolution.
    fps : float
        Capture rate of the analysed plate, Hz.
    bank : ModeBank or None
        The spectra (None for a mode file: only its modes can be shown).
    modes_path : Path
        Where Save writes the mode file.
    """

    source: Path
    kind: str
    roots: list[Path]
    rest: np.ndarray
    fps: float
    fps_fraction: object
    bank: ModeBank | None
    modes_path: Path
    plate_path: str | None
    rest_frame: int
    shot_path: Path | None = None
    selector: str | None = None
    mask: np.ndarray | None = None
    #: the objects of the modes last saved (or opened): what a render of a take uses as its matte
    objects: np.ndarray | None = None
    attributes: dict = field(default_factory=dict)
    #: the modes the page can ask for by id: every one opened, picked or saved, and the clicked ones
    #: most recently used within :data:`CLICK_MEMORY` bytes
    candidates: dict[int, Candidate] = field(default_factory=dict)
    selected: list[int] = field(default_factory=list)
    clicked: OrderedDict = field(default_factory=OrderedDict)
    #: every id's frequency, kept when its shape is dropped (a save fits the shapes again from these)
    frequencies: dict[int, float] = field(default_factory=dict)
    next_id: int = 0
    #: files the user named (``-o``): a save writes over them without asking; over any other
    #: existing file (the shot opened, a shipped example's mode file) only once the page confirms
    named: set = field(default_factory=set)
    auto: list[float] = field(default_factory=list)
    lock: threading.Lock = field(default_factory=threading.Lock)

    @property
    def size(self) -> tuple[int, int]:
        return self.rest.shape[1], self.rest.shape[0]

    # ---- modes
    def add(self, mode: Mode, requested: str, *, clicked: bool = False) -> Candidate:
        cid = self.next_id
        self.next_id += 1
        cand = Candidate(cid, mode, requested)
        self.candidates[cid] = cand
        self.frequencies[cid] = float(mode.frequency)
        if clicked:
            # a long session clicks hundreds of times (4.4 MB a 640x420 shape): keep the recent ones
            self.clicked[cid] = mode.shape.nbytes
            while len(self.clicked) > CLICKS_KEPT and sum(self.clicked.values()) > CLICK_MEMORY:
                old, _ = self.clicked.popitem(last=False)
                del self.candidates[old]
        return cand

    def candidate(self, cid: int) -> Candidate:
        if cid not in self.candidates:
            if 0 <= cid < self.next_id:
                raise RequestError(404, f"mode {cid}: no such mode any more (an old click; click the spectrum again)")
            raise RequestError(404, f"mode {cid}: no such mode")
        if cid in self.clicked:
            self.clicked.move_to_end(cid)
        return self.candidates[cid]

    def nyquist(self) -> float:
        return self.fps / 2

    def shape_at(self, frequency: float | None = None, band: tuple[float, float] | None = None) -> Candidate:
        """The mode at a clicked frequency (the strongest bin within ±max(2 bins, 1 %)) or in a band."""
        from vfxmodal.math.extract import extract_shapes, select_peaks

        nyq = self.nyquist()
        lo, hi = band if band else (frequency, frequency)
        for v in (lo, hi):
            if not (isinstance(v, float) and math.isfinite(v) and 0 < v <= nyq):
                raise RequestError(
                    400, f"frequency {v:g} Hz is outside 0-{nyq:g} Hz (the Nyquist limit at {self.fps:g} fps)"
                )
        if band and not lo < hi:
            raise RequestError(400, f"range {lo:g}-{hi:g} Hz: the low end must be below the high end")
        if self.bank is None:
            # a mode file: the nearest of its modes
            target = (lo + hi) / 2
            best = min(self.candidates.values(), key=lambda c: abs(c.mode.frequency - target))
            return best
        with self.lock:
            try:
                peaks = select_peaks(self.bank, freqs=[band if band else frequency])
                # a quick look from the bank (no pass over the plate per click); saving measures the
                # shapes at full resolution
                modeset = extract_shapes(self.bank, peaks, refine=False)
            except SelectionError as exc:
                raise RequestError(400, str(exc)) from None
            label = f"{lo:g}-{hi:g} Hz" if band else f"{frequency:g} Hz"
            cand = self.add(modeset.modes[0], label, clicked=True)
        release_freed_memory()
        return cand

    def field(self, cid: int) -> bytes:
        """A mode's shape as float16 (H, W, 4): Re φx, Re φy, Im φx, Im φy, carried past the object."""
        shape = self.candidate(cid).mode.shape
        ext = self._extend(shape)
        out = np.empty((*shape.shape[:2], 4), np.float16)
        out[..., 0], out[..., 1] = ext[..., 0].real, ext[..., 1].real
        out[..., 2], out[..., 3] = ext[..., 0].imag, ext[..., 1].imag
        return out.tobytes()

    def support(self) -> np.ndarray:
        """Pixels of the object, bool (H, W): the mask, or where any mode moves."""
        if self.objects is not None:
            return self.objects > 0  # the matte a render of these modes uses
        if self.mask is not None:
            return self.mask > 0  # every pixel a shape moves (shapes are shape × mask)
        from vfxmodal.math.synthesis import support

        if not self.candidates:
            return np.ones(self.rest.shape[:2], bool)
        return support(np.stack([c.mode.shape for c in self.candidates.values()])) > 0.5

    def _extend(self, shape: np.ndarray) -> np.ndarray:
        import scipy.ndimage as ndi

        sup = self.support()
        if sup.all():
            return shape
        if not hasattr(self, "_nearest") or self._nearest[0].shape != sup.shape:
            dist, idx = ndi.distance_transform_edt(~sup, return_indices=True)
            self._nearest = (dist, idx)
        dist, (iy, ix) = self._nearest
        ext = shape[iy, ix] * (dist <= EXTEND_PX)[..., None]
        ext[sup] = shape[sup]
        return ext

    def modeset(self, ids: list[int]) -> ModeSet:
        modes = [self.candidate(i).mode for i in ids]
        return ModeSet(modes, self.fps_fraction, None, 1.0, dict(self.attributes))

    def motion(self, ids: list[int]) -> bytes:
        """The filmed motion of the given modes over the analysed frames, as the page's coefficients:
        float32 (T, K, 2) of Re(q + offset) and −Im(q + offset) (:func:`vfxmodal.analysis.filmed_motion`),
        so that Σ Re(φ)·c₀ + Im(φ)·c₁ is the filmed displacement."""
        if self.bank is None:
            raise RequestError(404, "motion: a mode file holds no filmed motion; open the plate or a shot")
        if not ids:
            raise RequestError(400, "motion: select at least one mode")
        from vfxmodal.analysis import filmed_motion

        modeset = self.modeset(ids)
        if modeset.shape != self.bank.mask.shape:
            raise RequestError(400, "motion: these modes are not of the analysed plate's frame")
        with self.lock:
            q, offset = filmed_motion(self.bank, modeset)
        c = q + offset[None]
        return np.ascontiguousarray(np.stack([c.real, -c.imag], axis=2), np.float32).tobytes()

    def info(self) -> dict:
        from vfxmodal.math.synthesis import CONTACT_RADIUS

        w, h = self.size
        return {
            "source": str(self.source),
            "kind": self.kind,
            "width": w,
            "height": h,
            "fps": self.fps,
            "frames": None if self.bank is None else self.bank.frame_count,
            "spectrum": self.bank is not None,
            "modesPath": str(self.modes_path),
            "shot": str(self.shot_path) if self.shot_path else None,
            "selector": self.selector,
            "modes": [self.candidates[i].record() for i in self.selected],
            "nyquist": self.nyquist(),
            "extend": EXTEND_PX,
            # the page's pull reads the shapes as the simulation does: the same reach off the object
            "contactRadius": CONTACT_RADIUS,
        }

    def spectrum(self) -> dict:
        b = self.bank
        if b is None:
            return {"frequencies": [], "powerDb": [], "snrDb": [], "peaks": []}
        from vfxmodal.math.peaks import candidate_peaks

        db = lambda a: [round(float(v), 3) for v in 10 * np.log10(np.maximum(a, 1e-30))]  # noqa: E731
        peaks = candidate_peaks(b.frequencies, b.snr, b.power)
        return {
            "frequencies": [float(f) for f in b.frequencies],
            "powerDb": db(b.power),
            "snrDb": db(b.snr),
            "peaks": sorted(float(p.frequency) for p in peaks),
            "auto": self.auto,
        }

    def rest_png(self) -> bytes:
        import cv2

        img = (np.clip(self.rest, 0, 1) * 255 + 0.5).astype(np.uint8)
        ok, buf = cv2.imencode(".png", cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
        return buf.tobytes()

    def support_png(self) -> bytes:
        import cv2

        ok, buf = cv2.imencode(".png", self.support().astype(np.uint8) * 255)
        return buf.tobytes()

    # ---- paths
    def inside(self, text: str, what: str) -> Path:
        """A path the page named, relative to the first root (or absolute), if it lies under a root."""
        if not isinstance(text, str) or not text or "\0" in text:
            raise RequestError(400, f"{what}: expected a path, got {text!r}")
        p = Path(text)
        p = (p if p.is_absolute() else self.roots[0] / p).resolve()
        for root in self.roots:
            if p == root or root in p.parents:
                return p
        raise RequestError(
            403, f"{what}: {text} is outside the folders this viewer serves ({', '.join(map(str, self.roots))})"
        )

    def save(self, ids: list[int], *, confirmed: bool = False) -> dict:
        """Write the selection as the mode file (and into the shot's selector); returns what was written.

        Existing files the user did not name with ``-o`` are overwritten only when ``confirmed``
        (otherwise a 409 whose ``confirm`` lists them, for the page to ask)."""
        from vfxmodal.io.mask import matte_path
        from vfxmodal.io.modefile import write_modes
        from vfxmodal.math.extract import select_modes

        if not ids:
            raise RequestError(400, "modes: select at least one mode to save")
        targets = [self.modes_path, Path(matte_path(self.modes_path))]
        if self.shot_path and self.selector:
            targets.append(self.shot_path)
        over = [str(p) for p in targets if p.exists() and p.resolve() not in self.named]
        if over and not confirmed:
            raise RequestError(409, f"save: this overwrites {', '.join(over)}; confirm to go on", confirm=over)
        self.named |= {p.resolve() for p in targets}  # asked once: the next save goes ahead
        with self.lock:
            if self.bank is not None:
                # fit the selection jointly, as `vfxmodal modes --freqs` would (with several objects,
                # each object its own mode at each frequency)
                for i in ids:
                    if i not in self.frequencies:
                        self.candidate(i)  # the 404
                freqs = [self.frequencies[i] for i in ids]
                try:
                    _, modeset = select_modes(self.bank, freqs=freqs)
                except SelectionError as exc:
                    raise RequestError(400, str(exc)) from None
                modeset.attributes.update(self.attributes)
            else:
                modeset = self.modeset(ids)
            write_modes(self.modes_path, modeset, version=__version__)
            written = [str(self.modes_path)]
            if modeset.objects is not None:
                from vfxmodal.io.mask import matte_path, write_matte

                written.append(write_matte(matte_path(self.modes_path), modeset.objects))
            self.objects = modeset.objects
            if hasattr(self, "_nearest"):
                del self._nearest  # the support changed
            if self.shot_path and self.selector:
                from vfxmodal.app.take import set_selector_freqs

                set_selector_freqs(self.shot_path, self.selector, [m.frequency for m in modeset.modes])
                written.append(str(self.shot_path))
            self.selected = [self.add(m, "saved").id for m in modeset.modes]
        log.info("saved %s", ", ".join(written))
        return {"written": written, "modes": [self.candidates[i].record() for i in self.selected]}

    def save_take(self, body: dict) -> dict:
        from vfxmodal.app.take import TakeContext, check_take, take_shot
        from vfxmodal.io.atomic import atomic_write

        if self.plate_path is None:
            raise RequestError(400, "a take needs the plate: open the plate or a shot, not a mode file alone")
        try:
            sources = check_take(body.get("sources"), body.get("frames"), self.size)
            fps = _positive(body.get("fps"), "fps")
            scale = _positive(body.get("timeScale", 1.0), "timeScale")
            damp = body.get("dampings")
            if damp is not None and (
                not isinstance(damp, list) or not all(isinstance(d, int | float) and 0 <= d <= 10 for d in damp)
            ):
                raise ParameterError(f"dampings: expected a list of damping ratios 0-10, got {damp!r}")
        except ParameterError as exc:
            raise RequestError(400, f"take: {exc}") from None
        # what the request says is checked first: a malformed take is a 400 whatever the session's state
        if not self.modes_path.exists():
            raise RequestError(409, f"{self.modes_path}: save the modes before recording a take")
        name = body.get("name") or _next_take(self.roots[0] / "takes")
        if not isinstance(name, str) or not name.replace("_", "").replace("-", "").isalnum():
            raise RequestError(400, f"name: expected letters, digits, _ and -, got {name!r}")
        path = self.inside(f"takes/{name}.yaml", "name")
        ctx = TakeContext(self.plate_path, self.fps, str(self.modes_path), fps, self.rest_frame, scale, damp)
        text = take_shot(sources, body["frames"], ctx, path, name)
        with atomic_write(path) as tmp:
            Path(tmp).write_text(text)
        log.info("wrote the take %s (%d frames)", path, body["frames"])
        return {"path": str(path), "relative": os.path.relpath(path, self.roots[0]), "text": text}

    def load_take(self, text_path: str) -> dict:
        from vfxmodal.app.take import read_take

        path = self.inside(text_path, "path")
        if not path.is_file():
            raise RequestError(404, f"path: {text_path}: no such take")
        try:
            sources, frames, settings = read_take(path.read_text())
        except (ParameterError, UnicodeDecodeError) as exc:
            raise RequestError(400, f"{text_path}: {exc}") from None
        return {"sources": sources, "frames": frames, **settings}


def _positive(v, what: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
        raise ParameterError(f"{what}: expected a positive number, got {v!r}")
    return float(v)


def _next_take(folder: Path) -> str:
    n = 1
    while (folder / f"take_{n:03d}.yaml").exists():
        n += 1
    return f"take_{n:03d}"


def _rest(plate, frame: int | None, size: tuple[int, int] | None) -> np.ndarray:
    import cv2

    rgb = plate.read_rgb(frame)
    if size is not None and rgb.shape[:2] != size:
        rgb = cv2.resize(rgb, (size[1], size[0]), interpolation=cv2.INTER_AREA)
    return rgb


def _source_kind(source: str, fps, mask, frames) -> str:
    """ "shot", "modes" (a mode file) or "plate"; --fps/--mask/--frames with a shot or a mode file is a
    mistake, said here."""
    low = source.lower()
    kind = "plate"
    if low.endswith((".yaml", ".yml")):
        kind = "shot"
    elif low.endswith(".exr") and "#" not in source and "%" not in source and "@" not in source:
        from vfxmodal.io.modefile import read_mode_header

        try:
            read_mode_header(source)
            kind = "modes"
        except VfxmodalError:
            pass
    if kind != "plate" and (fps or mask or frames):
        has = "a shot says them in its nodes" if kind == "shot" else "a mode file has its modes"
        raise ParameterError(f"--fps, --mask and --frames are for a plate; {has}")
    return kind


def open_session(
    source: str,
    *,
    fps: float | None = None,
    mask: str | None = None,
    frames: str | None = None,
    output: str | None = None,
    cache_dir: str | None = None,
) -> Session:
    """Open a plate, a mode file or a shot for viewing (the analysis through the disk cache)."""
    from vfxmodal.io.mask import matte_path
    from vfxmodal.io.modefile import read_modes

    kind = _source_kind(source, fps, mask, frames)
    path = Path(source)
    if kind == "shot":
        session = _open_shot(path.resolve(), output, cache_dir)
    elif kind == "modes":
        session = _modes_session(path.resolve(), read_modes(source), Path(output or source).resolve())
    else:
        session = _open_plate(source, fps, mask, frames, output, cache_dir)
    if output:
        session.named = {Path(output).resolve(), Path(matte_path(output)).resolve()}
    return session


def check_source(
    source: str,
    *,
    fps: float | None = None,
    mask: str | None = None,
    frames: str | None = None,
    cache_dir: str | None = None,
) -> bool:
    """What can be said of a source before its analysis, in a moment: raises the user's mistakes
    (a shot's problems, a plate that cannot be read, a mask of the wrong size). Returns whether
    opening it needs an analysis (a plate or a shot; a mode file opens at once)."""
    kind = _source_kind(source, fps, mask, frames)
    if kind == "shot":
        from vfxmodal.graph.shot import load_shot

        load_shot(Path(source), cache_dir=cache_dir)
    elif kind == "plate":
        from vfxmodal.io.mask import read_mask
        from vfxmodal.io.plate import Plate

        plate = Plate(source, fps=fps, frame_range=frames)
        if mask:
            read_mask(mask, plate)
    return kind != "modes"


def _modes_session(path: Path, modeset: ModeSet, out: Path) -> Session:
    from vfxmodal.io.plate import Plate

    h, w = modeset.shape
    plate_path = modeset.attributes.get("vfxmodal/plate")
    rest, rest_frame = np.full((h, w, 3), 0.5, np.float32), 1
    try:
        plate = Plate(plate_path, fps=float(modeset.fps)) if plate_path else None
    except VfxmodalError:
        plate = None
    if plate is not None and modeset.roi is None and modeset.downscale == 1:
        rest_frame = plate.first_frame
        rest = _rest(plate, None, (h, w))
    else:
        plate_path = None
        log.warning("%s: the plate it was made from is not readable here; showing grey", path)
    s = Session(
        path,
        "modes",
        _roots(path, out),
        rest,
        float(modeset.fps),
        modeset.fps,
        None,
        out,
        plate_path,
        rest_frame,
        attributes=dict(modeset.attributes),
        objects=modeset.objects,
    )
    s.selected = [s.add(m, "file").id for m in modeset.modes]
    s.auto = [float(m.frequency) for m in modeset.modes]
    return s


def _roots(*paths: Path) -> list[Path]:
    roots: list[Path] = []
    for p in paths:
        folder = p.resolve().parent
        if folder not in roots:
            roots.append(folder)
    return roots


def plate_analysis(source, fps=None, mask=None, frames=None, cache_dir=None):
    """The analysis of a plate as a shot graph, read → flow → mode_bank → selector (nodes ``bank``
    and ``select``): what ``vfxmodal view PLATE`` evaluates, so that whoever else evaluates it (the
    demo) leaves the analysis in the same disk cache."""
    from vfxmodal.graph.shot import build_shot

    nodes = {
        "plate": {"op": "read", "params": {"path": os.path.abspath(source), **({"fps": fps} if fps else {})}},
        "flow": {
            "op": "flow",
            "inputs": {"plate": "plate"},
            "params": {
                **({"mask": os.path.abspath(mask)} if mask else {}),
                **({"plate_frames": frames} if frames else {}),
            },
        },
        "bank": {"op": "mode_bank", "inputs": {"flow": "flow"}},
        "select": {"op": "selector", "inputs": {"bank": "bank"}},
    }
    doc = {"vfxmodal": 1, "shot": "view", "frames": "1-1", "fps": 24, "nodes": nodes}
    return build_shot(doc, folder=os.getcwd(), cache_dir=cache_dir)


def _open_plate(source, fps, mask, frames, output, cache_dir) -> Session:
    """A plate: its :func:`plate_analysis` (so the cache is shared)."""
    graph = plate_analysis(source, fps, mask, frames, cache_dir)
    out = Path(output or "modes.exr").resolve()
    return _graph_session(Path(source).resolve(), "plate", graph, "bank", "select", out, None)


def _open_shot(path: Path, output, cache_dir) -> Session:
    from vfxmodal.graph.shot import load_shot
    from vfxmodal.io.modefile import read_modes

    graph = load_shot(path, cache_dir=cache_dir)
    ops = {name: node.type.op for name, node in graph.nodes.items()}
    selectors = [n for n, op in ops.items() if op == "selector"]
    if selectors:
        sel = selectors[0]
        bank = graph.nodes[sel].inputs["bank"][0]
        out = Path(output).resolve() if output else path.with_suffix(".modes.exr")
        return _graph_session(path, "shot", graph, bank, sel, out, path)
    files = [n for n, op in ops.items() if op == "modes"]
    if not files:
        raise ParameterError(f"{path}: the shot has no selector or modes node to view")
    mode_path = Path(graph.nodes[files[0]].params["path"])
    s = _modes_session(path, read_modes(mode_path), Path(output).resolve() if output else mode_path.resolve())
    s.kind, s.shot_path = "shot", path
    s.roots = _roots(path, mode_path, s.modes_path)
    reads = [n for n, op in ops.items() if op == "read"]
    if reads:
        clip = graph.evaluate(reads[0], graph.shot.frames[0])
        s.plate_path = clip.path
        s.rest_frame = clip.plate().first_frame
        s.rest = _rest(clip.plate(), None, s.rest.shape[:2])
    return s


def _graph_session(source: Path, kind: str, graph, bank_node: str, selector: str, out: Path, shot) -> Session:
    first = graph.shot.frames[0]
    log.info("reading the analysis (from the cache when it was done before)")
    bank = graph.evaluate(bank_node, first)
    try:
        picked = graph.evaluate(selector, first)
    except VfxmodalError as exc:  # a plate with no automatic mode: the user picks on the spectrum
        log.warning("%s", exc)
        picked = None
    plate = bank.plate
    fl = graph.nodes[graph.nodes[bank_node].inputs["flow"][0]]
    clip = graph.evaluate(fl.inputs["plate"][0], first)
    rest_frame = plate.first_frame
    s = Session(
        source,
        kind,
        _roots(out, source) if kind == "plate" else _roots(source, out),  # takes go beside the mode file
        _rest(plate, rest_frame, None),
        float(bank.fps),
        plate.fps_fraction,
        bank,
        out,
        clip.path,
        rest_frame,
        shot_path=shot,
        selector=selector if shot else None,
        mask=bank.mask if bank.masked else None,
    )
    if picked is not None:
        s.attributes = dict(picked.attributes)
        s.selected = [s.add(m, "auto").id for m in picked.modes]
        s.auto = [float(m.frequency) for m in picked.modes]
    return s


# --- the server --------------------------------------------------------------------------------


def make_app(session: Session):
    """The aiohttp application of a session."""
    from aiohttp import web

    def error(status: int, message: str):
        return web.json_response({"error": message}, status=status)

    @web.middleware
    async def errors(request, handler):
        try:
            return await handler(request)
        except RequestError as exc:
            return web.json_response({"error": str(exc), **exc.extra}, status=exc.status)
        except VfxmodalError as exc:
            return error(400, str(exc))
        except web.HTTPException as exc:
            if exc.status >= 400:
                return error(exc.status, exc.reason or "refused")
            raise
        except Exception as exc:  # a bug: say so, no traceback page
            log.exception("viewer: internal error on %s", request.path)
            return error(500, f"internal error: {type(exc).__name__}: {exc}")

    async def run(fn, *args):
        return await asyncio.get_running_loop().run_in_executor(None, fn, *args)

    async def index(request):
        return web.FileResponse(STATIC / "index.html", headers={"Cache-Control": "no-store"})

    async def static(request):
        name = request.match_info["name"]
        allowed = {p.name: p for p in STATIC.iterdir() if p.is_file()}
        if name not in allowed:
            raise RequestError(404, f"{name}: no such file of the viewer")
        return web.FileResponse(allowed[name], headers={"Cache-Control": "no-store"})

    async def no_icon(request):
        return web.Response(status=204)

    async def info(request):
        return web.json_response(session.info())

    async def spectrum(request):
        return web.json_response(await run(session.spectrum))

    async def rest(request):
        return web.Response(body=await run(session.rest_png), content_type="image/png")

    async def support(request):
        return web.Response(body=await run(session.support_png), content_type="image/png")

    def number(request, key: str) -> float:
        text = request.query.get(key)
        try:
            v = float(text)
        except (TypeError, ValueError):
            raise RequestError(400, f"{key}: expected a number in Hz, got {text!r}") from None
        return v

    async def mode(request):
        if "range" in request.query:
            lo, _, hi = request.query["range"].partition("-")
            try:
                band = (float(lo), float(hi))
            except ValueError:
                raise RequestError(400, f"range: expected LOW-HIGH in Hz, got {request.query['range']!r}") from None
            cand = await run(lambda: session.shape_at(band=band))
        else:
            cand = await run(session.shape_at, number(request, "frequency"))
        return web.json_response(cand.record())

    def ident(request) -> int:
        text = request.match_info["id"]
        if not text.isdigit():
            raise RequestError(404, f"mode {text}: no such mode")
        return int(text)

    async def shape(request):
        cid = ident(request)
        body = await run(session.field, cid)
        w, h = session.size
        return web.Response(
            body=body,
            content_type="application/octet-stream",
            headers={"X-Shape": f"{h},{w},4", "X-Dtype": "float16"},
        )

    async def motion(request):
        text = request.query.get("modes", "")
        try:
            ids = [int(v) for v in text.split(",") if v.strip()]
        except ValueError:
            raise RequestError(400, f"modes: expected mode ids like 1,2,3, got {text!r}") from None
        for i in ids:
            session.candidate(i)  # the 404
        body = await run(session.motion, ids)
        return web.Response(
            body=body,
            content_type="application/octet-stream",
            headers={"X-Shape": f"{len(body) // (8 * len(ids))},{len(ids)},2", "X-Dtype": "float32"},
        )

    async def body_json(request) -> dict:
        if request.content_length is not None and request.content_length > MAX_BODY:
            raise RequestError(413, f"request body of {request.content_length} bytes; at most {MAX_BODY}")
        try:
            body = json.loads(await request.read())
        except (ValueError, UnicodeDecodeError):
            raise RequestError(400, "expected a JSON body") from None
        if not isinstance(body, dict):
            raise RequestError(400, "expected a JSON object")
        return body

    async def save(request):
        body = await body_json(request)
        ids = body.get("modes")
        if not isinstance(ids, list) or not all(isinstance(i, int) and not isinstance(i, bool) for i in ids):
            raise RequestError(400, f"modes: expected a list of mode ids, got {ids!r}")
        for i in ids:
            if i not in session.frequencies:  # a dropped click is known by its frequency, enough to save
                session.candidate(i)
        confirmed = body.get("confirm") is True
        return web.json_response(await run(lambda: session.save(ids, confirmed=confirmed)))

    async def take_post(request):
        return web.json_response(await run(session.save_take, await body_json(request)))

    async def take_get(request):
        return web.json_response(await run(session.load_take, request.query.get("path", "")))

    app = web.Application(middlewares=[errors], client_max_size=MAX_BODY)
    app.router.add_get("/", index)
    app.router.add_get("/favicon.ico", no_icon)
    app.router.add_get("/static/{name}", static)
    app.router.add_get("/api/session", info)
    app.router.add_get("/api/spectrum", spectrum)
    app.router.add_get("/api/rest.png", rest)
    app.router.add_get("/api/support.png", support)
    app.router.add_get("/api/mode", mode)
    app.router.add_get("/api/shape/{id}", shape)
    app.router.add_get("/api/motion", motion)
    app.router.add_post("/api/save", save)
    app.router.add_post("/api/take", take_post)
    app.router.add_get("/api/take", take_get)
    return app


class PendingSession:
    """A session still being opened (the analysis of a long clip takes minutes): the page is served
    at once, and every request for the session is a 503 carrying the analysis's latest progress line
    until it is ready (then it is the session itself), or the error that stopped it."""

    def __init__(self, opener) -> None:
        self.value: Session | None = None
        self.failure: str | None = None
        self.progress = "starting the analysis"
        self.done = threading.Event()
        threading.Thread(target=self._open, args=(opener,), daemon=True).start()

    def _open(self, opener) -> None:
        pending = self

        class Lines(logging.Handler):
            def emit(self, record):
                pending.progress = record.getMessage()

        handler = Lines(logging.INFO)
        log.addHandler(handler)
        try:
            self.value = opener()
        except VfxmodalError as exc:
            self.failure = str(exc)
            log.error("%s", exc)
        except Exception as exc:  # a bug: said in the page and the terminal
            self.failure = f"internal error: {type(exc).__name__}: {exc}"
            log.exception("viewer: opening failed")
        finally:
            log.removeHandler(handler)
            self.done.set()

    def __getattr__(self, name):
        if self.value is not None:
            return getattr(self.value, name)
        if self.failure is not None:
            raise RequestError(400, self.failure)
        raise RequestError(503, f"analysing: {self.progress}", progress=True)


def serve(session, host: str = "127.0.0.1", port: int = 0, open_browser: bool = True, ready=None) -> None:
    """Serve until interrupted; prints the URL at once. ``session`` is a Session or a function that
    opens one (served through :class:`PendingSession` while it runs). ``ready(url)`` is called once
    listening (tests)."""
    from aiohttp import web

    if not isinstance(session, Session):
        session = PendingSession(session)

    async def main():
        runner = web.AppRunner(make_app(session), access_log=None)
        await runner.setup()
        site = web.TCPSite(runner, host, port)
        await site.start()
        sock = site._server.sockets[0]
        bound = sock.getsockname()[1]
        url = f"http://{'127.0.0.1' if host in ('0.0.0.0', '') else host}:{bound}/"
        print(f"vfxmodal view: {url}  (Ctrl-C to stop)", flush=True)
        if open_browser:
            import webbrowser

            webbrowser.open(url)
        if ready:
            ready(url)
        try:
            await asyncio.Event().wait()
        finally:
            await runner.cleanup()

    try:
        asyncio.run(main())
    except KeyboardInterrupt:
        pass
