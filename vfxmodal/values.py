"""The values that travel between the stages: modes, mode sets, banks, trajectories, tracks, forces,
images and regions of interest, and the facts validation knows of them before any is computed.

Plain dataclasses of arrays and numbers, with no behaviour beyond reading their own fields: the
floor every other layer stands on (:mod:`vfxmodal.math` computes them, :mod:`vfxmodal.io` reads and
writes them, :mod:`vfxmodal.graph` caches them as data, never as pickles, and names their kinds in
:mod:`vfxmodal.graph.kinds`). This module imports nothing of vfxmodal but its errors.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from fractions import Fraction
from typing import TYPE_CHECKING

import numpy as np

from vfxmodal.errors import ParameterError, renamed

if TYPE_CHECKING:  # annotations only: a bank holds the plate it was measured on and its volume
    from vfxmodal.io.plate import Plate
    from vfxmodal.io.volume import DiskVolume


@dataclass(frozen=True)
class Facts:
    """What validation knows of a node's output without computing it; a field is None when unknown.

    Attributes
    ----------
    fps : float or None
        Capture frame rate of the plate (or of the analysis that made the modes), Hz.
    frame_range : (int, int) or None
        First and last plate frame, inclusive.
    size : (int, int) or None
        (width, height) in pixels of the frame the value covers.
    offset : int or None
        Shot frame minus plate frame.
    count : int or None
        Number of modes.
    frequencies : tuple of float or None
        The modes' frequencies, Hz.
    points : tuple of (float, float) or None
        Where a force acts, in plate pixels (every key of a curve).
    """

    fps: float | None = None
    frame_range: tuple[int, int] | None = None
    size: tuple[int, int] | None = None
    offset: int | None = None
    count: int | None = None
    frequencies: tuple[float, ...] | None = None
    points: tuple[tuple[float, float], ...] | None = None

    def __bool__(self) -> bool:
        """Whether anything is known."""
        return any(getattr(self, f) is not None for f in self.__dataclass_fields__)


@dataclass(frozen=True)
class Roi:
    """A region of interest in source-plate pixels: left, top, width, height."""

    x: int
    y: int
    w: int
    h: int

    @classmethod
    def parse(cls, text: str | tuple[int, int, int, int] | list[int]) -> Roi:
        """Parse ``"X,Y,W,H"`` (or a 4-sequence) into a :class:`Roi`."""
        try:
            parts = [int(v) for v in (text.replace(" ", "").split(",") if isinstance(text, str) else text)]
        except (TypeError, ValueError):
            parts = []
        if len(parts) != 4 or parts[2] <= 0 or parts[3] <= 0 or parts[0] < 0 or parts[1] < 0:
            raise ParameterError(f"roi: expected X,Y,W,H with W,H > 0 and X,Y >= 0, got {text!r}")
        return cls(*parts)

    def __str__(self) -> str:
        return f"{self.x},{self.y},{self.w},{self.h}"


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

    def facts(self) -> Facts:
        """Its count, frame rate and frequencies (the size only where the modes cover a whole plate)."""
        whole = self.roi is None and self.downscale == 1
        return Facts(
            fps=float(self.fps),
            count=len(self.modes),
            frequencies=tuple(float(m.frequency) for m in self.modes),
            size=self.shape[::-1] if whole and self.modes else None,
        )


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
    def frame_count(self) -> int:
        """Frames measured, T."""
        return self.volume.shape[0]

    @property
    def frames(self) -> int:
        """The old name of :attr:`frame_count` (warns)."""
        renamed("ModeBank.frames", "ModeBank.frame_count")
        return self.frame_count

    @property
    def resolution(self) -> float:
        """Frequency resolution fps / T, Hz."""
        return self.fps / self.frame_count

    def facts(self) -> Facts:
        """Its frame rate."""
        return Facts(fps=float(self.fps))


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
