"""The kinds of value that travel between nodes: one registry, one module defining the types.

A node declares the kind of each input and of its output by name (``image``, ``modes``, ...).
:data:`KINDS` maps each name to the Python type(s) a value of that kind is; the engine checks
every node's output against its declared kind, and the shot loader checks every connection.
A plugin that needs a kind of its own registers it with :func:`register`.

The value types are plain dataclasses of arrays and numbers, so that the disk cache can store
them as data (:mod:`vfxmodal.graph.cache`), never as pickles.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from fractions import Fraction
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from vfxmodal.io.plate import Plate
    from vfxmodal.io.volume import DiskVolume


@dataclass
class Clip:
    """A plate in the graph: frame ``f`` of the shot is plate frame ``f − offset``.

    The plate is opened once per clip and kept (a video reader seeks from the nearest keyframe).
    """

    path: str
    fps: float | None
    offset: int
    colorspace: str

    def plate(self, frames: str | None = None) -> Plate:
        """The plate, opened (a fresh reader limited to ``frames`` when given)."""
        from vfxmodal.io.plate import Plate

        if frames is not None:
            return Plate(self.path, fps=self.fps, frames=frames)
        if getattr(self, "_plate", None) is None:
            self._plate = Plate(self.path, fps=self.fps)
        return self._plate

    def facts(self) -> dict:
        """What validation needs to know of the plate: ``fps``, ``frames`` (first, last), ``size``
        (width, height) and ``offset``."""
        plate = self.plate()
        first, last = plate.frame_numbers[0], plate.frame_numbers[-1]
        return {"fps": plate.fps, "frames": (first, last), "size": (plate.width, plate.height), "offset": self.offset}

    def rgba(self, plate_frame: int) -> np.ndarray:
        """One plate frame as scene-linear premultiplied RGBA float32 (H, W, 4), alpha 1."""
        rgb = self.plate().read_linear_rgb(plate_frame, self.colorspace)
        return np.dstack([rgb, np.ones(rgb.shape[:2], np.float32)])


@dataclass
class FlowSpec:
    """How a plate's displacements are to be measured (the flow node's output; mode_bank does it)."""

    clip: Clip
    method: str
    sigma: float
    frames: str | None
    mask: str | None
    levels: int | None


@dataclass
class ModeBank:
    """Candidate modes of a plate: the power spectrum and what is needed to read any shape.

    Attributes
    ----------
    plate : Plate
    fps : float
        Capture frame rate, Hz.
    frequencies, power : ndarray, shape (T // 2 + 1,)
        Frequency axis (Hz) and mask-weighted power spectrum (px²).
    snr : ndarray, shape (T // 2 + 1,)
        Detection spectrum (:func:`vfxmodal.math.spectra.detection_spectrum`), a linear ratio.
    floor : ndarray of float32, shape (B, h·w)
        Per-pixel noise floor (multitaper block medians) on ``grid``.
    weights : ndarray of float32, shape (h·w,)
        Mask × confidence of each pixel of ``grid``.
    mask : ndarray of float32, shape (H, W)
        Object mask at analysis resolution (all ones without a mask).
    masked : bool
        Whether the user gave the mask (shapes are then zero outside it).
    volume : ndarray or DiskVolume of float32, shape (T, 2, h·w)
        Filtered displacements on the filter's decimated grid ``grid`` (h, w); a
        :class:`~vfxmodal.io.volume.DiskVolume` when it is too large for memory.
    grid : (int, int)
        Grid of ``volume`` and of the floor.
    settings : dict
        Method and parameters, recorded in the mode file.
    flow_options : dict
        Options of the displacement estimator.
    timings : dict
        Seconds per stage.
    objects : ndarray of uint8, shape (H, W), or None
        With several objects (masks): each pixel's object, 1..N, 0 off them; ``mask`` is their union,
        and each object gets its own picks and shapes. None: one object.
    """

    plate: Plate
    fps: float
    frequencies: np.ndarray
    power: np.ndarray
    snr: np.ndarray
    floor: np.ndarray
    weights: np.ndarray
    mask: np.ndarray
    masked: bool
    volume: np.ndarray | DiskVolume
    grid: tuple[int, int]
    settings: dict
    flow_options: dict
    timings: dict = field(default_factory=dict)
    objects: np.ndarray | None = None

    @property
    def frames(self) -> int:
        return self.volume.shape[0]

    @property
    def resolution(self) -> float:
        """Frequency resolution fps / T, Hz."""
        return self.fps / self.frames

    def noise_floor(self, frequency: float) -> np.ndarray:
        """Each pixel's noise power at ``frequency`` in the units of :func:`dft_at` (px², both components).

        The multitaper floor (unit-energy tapers) is scaled by 4·Σw²/(Σw)², the ratio of the analysis
        window's noise gain to its amplitude calibration.
        """
        from vfxmodal.math.spectra import floor_at, window

        row = floor_at(self.floor, self.frames, int(round(frequency / self.resolution)))
        win = window(self.frames)
        return row * np.float32(4 * (win**2).sum() / win.sum() ** 2)


@dataclass
class Mode:
    """One image-space mode.

    Attributes
    ----------
    frequency : float
        Damped natural frequency in Hz.
    damping : float
        Modal damping ratio ξ (dimensionless); an upper bound when ``damping_resolved`` is False.
    shape : ndarray of complex64, shape (H, W, 2)
        Complex displacement (x, y) in pixels per unit modal coordinate.
    damping_resolved : bool
        Whether the spectral peak was wide enough to measure the damping.
    power : float
        Mean squared displacement amplitude inside the mask at this frequency, px².
    mpc : float
        Modal phase collinearity of the pixels that move significantly (1: a standing mode; noise ≪ 1).
    snr_db : float
        How far the pixels that move most rise above their noise floor at this frequency, dB.
    frequency_error, damping_error : float
        Standard errors of the modal fit (Hz, and as a damping ratio); NaN when unknown.
    kind : {"mode", "operating"}
        A standing mode (its pixels move in phase) or an operating deflection shape: a coherent line
        whose pixels do not (a running machine, a travelling wave), its shape complex; both render
        alike.
    object : int
        The object it moves: its label in the mode set's ``objects`` (1 when there is one object).
    """

    frequency: float
    damping: float
    shape: np.ndarray
    damping_resolved: bool = True
    power: float = 0.0
    mpc: float = float("nan")
    snr_db: float = float("nan")
    frequency_error: float = float("nan")
    damping_error: float = float("nan")
    object: int = 1
    kind: str = "mode"


@dataclass
class ModeSet:
    """An ordered set of modes with the plate facts needed to use them.

    Attributes
    ----------
    modes : list of Mode
        In ascending frequency.
    fps : Fraction
        Capture frame rate of the analysed plate.
    roi : str or None
        ``X,Y,W,H`` in source pixels when the analysis was cropped.
    downscale : float
        Downscale factor of the analysis (1 for full resolution).
    attributes : dict
        Further header attributes (provenance, analysis settings), written to every part.
    objects : ndarray of uint8, shape (H, W), optional
        Where the objects the modes move are: 0 off every object, i on object i (a mode's
        ``object``). None when unknown (a mode file of an earlier format, a hand-made basis).
    """

    modes: list[Mode]
    fps: Fraction
    roi: str | None = None
    downscale: float = 1.0
    attributes: dict = field(default_factory=dict)
    objects: np.ndarray | None = None

    @property
    def shape(self) -> tuple[int, int]:
        """(height, width) of the mode images."""
        return self.modes[0].shape.shape[:2]

    @property
    def frequencies(self) -> np.ndarray:
        return np.array([m.frequency for m in self.modes])

    def stacked(self) -> np.ndarray:
        """All shapes as one complex64 array of shape (K, H, W, 2)."""
        return np.stack([m.shape for m in self.modes])


@dataclass
class ForceSource:
    """One interaction on the object, in plate pixels and shot frames.

    kind ``force``: a force at ``point`` along ``direction`` with a (keyframed) ``strength``: with
    ``units`` "px" the static deflection it causes there (the same number sags any object as much),
    with "modal" px/s² per unit modal mass (a mode with |φ(p)| = 1 px deflects strength/ω² px),
    acting from ``at[0]`` (default: always) until ``release`` (default: never) — a rider's weight.
    kind ``impulse``: at each frame of ``at``, a velocity kick of ``strength`` px/s along the direction.
    kind ``pull``: from ``at[0]`` until ``release`` the state is set so that ``point`` is displaced by
    ``strength`` px along the direction (``maximize: displacement``, Eq. 15–16) or moves at
    ``strength`` px/s (``maximize: velocity``, Eq. 17); after ``release`` the object rings freely.
    """

    kind: str
    point: Callable[[float], np.ndarray]
    direction: Callable[[float], np.ndarray]
    strength: Callable[[float], float]
    at: list[int] = field(default_factory=list)
    release: int | None = None
    maximize: str = "displacement"
    #: a force's strength: "px", the static deflection it causes at its point along its direction,
    #: or "modal", px/s² per unit modal mass
    units: str = "modal"
    #: the strength is per second of playback (a followed track's velocity): run() converts it to
    #: the simulation's seconds, so that a slow-motion shot is pushed by the same motion
    per_playback_second: bool = False


@dataclass
class Trajectory:
    """Simulated modal state at every shot frame.

    Attributes
    ----------
    frames : list of int
    state : ndarray, shape (T, K, 2)
        Modal displacement ϱ and velocity ϱ̇ per frame and mode.
    omega : ndarray, shape (K,)
        Undamped natural angular frequencies (rad/s).
    """

    frames: list[int]
    state: np.ndarray
    omega: np.ndarray

    def q(self, frame: int) -> np.ndarray:
        """Complex modal coordinates q = ϱ − iϱ̇/ω at a shot frame (paper §4.4)."""
        try:
            n = self.frames.index(frame)
        except ValueError:
            raise ValueError(f"frame {frame} was not simulated") from None
        s = self.state[n]
        return s[:, 0] - 1j * s[:, 1] / self.omega


@dataclass
class Track:
    """Tracked points over shot frames.

    Attributes
    ----------
    frames : ndarray of int, shape (F,)
        Consecutive shot frames.
    points : ndarray of float, shape (F, N, 2)
        (x, y) in plate pixels, top-left origin; NaN where a point is lost.
    confidence : ndarray of float, shape (F, N)
        1 for a sure position, 0 for a lost point.
    """

    frames: np.ndarray
    points: np.ndarray
    confidence: np.ndarray

    def position(self, frame: float, index: int = 0) -> np.ndarray:
        """(x, y) of a point at a (fractional) frame, linearly interpolated, held beyond the ends."""
        f = np.clip(frame, self.frames[0], self.frames[-1])
        i = min(int(np.floor(f - self.frames[0])), len(self.frames) - 2) if len(self.frames) > 1 else 0
        if len(self.frames) == 1:
            return self.points[0, index].copy()
        t = f - self.frames[i]
        return (1 - t) * self.points[i, index] + t * self.points[i + 1, index]

    def lost(self, index: int = 0) -> list[int]:
        return [int(f) for f, c in zip(self.frames, self.confidence[:, index], strict=True) if c <= 0]


@dataclass
class Image:
    """A frame in the graph.

    Attributes
    ----------
    rgba : ndarray of float32, shape (H, W, 4)
        Scene-linear, premultiplied colour.
    layers : dict of str to ndarray of float32, shape (H, W)
        Data channels by EXR name (a warp's: ``forward.u/v``, ``backward.u/v``, ``displacement.x/y`` in px, y up;
        ``stmap.u/v``; ``holes.A``, ``matte.A`` in [0, 1]); never colour-managed.
    """

    rgba: np.ndarray
    layers: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def shape(self) -> tuple[int, int]:
        return self.rgba.shape[:2]


@dataclass
class WriteJob:
    """One frame to write: the render loop runs these, possibly in parallel."""

    path: str
    channels: dict
    header: dict
    compression: str

    def run(self) -> str:
        from vfxmodal.io.exr import write_exr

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
