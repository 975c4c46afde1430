"""Synthetic plates with known modes: the ground truth for tests, the demo and the benchmarks.

A scene is one or more textured cantilever bars, clamped at the left against a textured static
background. Each bar vibrates as a known sum of modes (Euler–Bernoulli cantilever shapes at chosen
frequencies and damping ratios), driven by broadband random forces, so every mode shows up as a
Lorentzian peak as it does in real ambient footage. Frames are rendered by exact backward warping
of band-limited textures (cubic splines, no fixed-point interpolation), with sub-pixel motion,
sensor noise and 8-bit quantisation; :func:`write_video` adds lossy compression.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np
import scipy.ndimage as ndi

from vfxmodal.math.simulate import simulate
from vfxmodal.values import Mode, ModeSet

# Euler–Bernoulli cantilever eigenvalues βL for the first modes
_BETA = (1.8751040687, 4.6940911330, 7.8547574382, 10.9955407349)


def cantilever_shape(s: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Cantilever mode ``n`` (0-based) at s = x/L in [0, 1]: deflection and its slope d/ds.

    Normalised so that the tip deflection is 1; zero for s < 0 (the clamp).
    """
    b = _BETA[n]
    sig = (np.cosh(b) + np.cos(b)) / (np.sinh(b) + np.sin(b))
    sc = np.clip(s, 0.0, 1.0)
    y = np.cosh(b * sc) - np.cos(b * sc) - sig * (np.sinh(b * sc) - np.sin(b * sc))
    dy = b * (np.sinh(b * sc) + np.sin(b * sc) - sig * (np.cosh(b * sc) - np.cos(b * sc)))
    norm = np.cosh(b) - np.cos(b) - sig * (np.sinh(b) - np.sin(b))  # deflection at the tip
    y, dy = y / norm, dy / norm
    return np.where(s < 0, 0.0, y), np.where(s < 0, 0.0, dy)


def smooth_modes(
    k: int, size: tuple[int, int], rng: np.random.Generator, *, twist: float, where: np.ndarray | None = None
):
    """K smooth random complex mode shapes over a frame (every pixel moves unless ``where`` masks
    it): a ModeSet at 24 fps, modes at 1 + 0.7·i Hz, 2 % damping, mode i's phase turned by twist·i.
    The worst case for synthesis and the splat (benchmarks, synthesis tests)."""
    h, w = size
    y, x = np.mgrid[0:h, 0:w].astype(np.float32)
    modes = []
    for i in range(k):
        fx, fy, ph = rng.uniform(0.5, 4, 3)
        base = np.sin(2 * np.pi * (fx * x / w + fy * y / h) + ph)
        shape = np.stack([0.3 * base, base * np.cos(2 * np.pi * y / h)], -1).astype(np.complex64)
        shape *= np.complex64(np.exp(twist * 1j * i))
        if where is not None:
            shape[~where] = 0
        modes.append(Mode(1.0 + 0.7 * i, 0.02, shape))
    return ModeSet(modes, fps=24)


def band_limited_texture(shape: tuple[int, int], rng: np.random.Generator, fmax: float = 0.2) -> np.ndarray:
    """Random texture with spatial frequencies between ~0.02 and ``fmax`` cycles/px, mean 0, std 1."""
    noise = rng.standard_normal(shape)
    fy = np.fft.fftfreq(shape[0])[:, None]
    fx = np.fft.rfftfreq(shape[1])[None, :]
    r = np.sqrt(fx**2 + fy**2)
    with np.errstate(divide="ignore"):
        env = np.exp(-0.5 * (np.log2(np.maximum(r, 1e-6) / (fmax / 3)) / 1.1) ** 2)
    env[r > fmax * 1.25] = 0
    env[0, 0] = 0
    tex = np.fft.irfft2(np.fft.rfft2(noise) * env, s=shape)
    return (tex / tex.std()).astype(np.float32)


@dataclass
class Bar:
    """A bar in the scene, in pixels: clamp at (x0, y), free tip (or second clamp) at x1 along its axis
    (length x1 − x0), thickness across it.

    ``angle`` turns the bar about its clamp, degrees (0: pointing right; −90: upright, growing up from
    the clamp). ``support`` is ``"cantilever"`` (clamped at x0, free at x1: Euler–Bernoulli bending
    modes, sections turning with the slope) or ``"string"`` (held at both ends: sin((n + 1)πs)
    across it, harmonics at integer ratios).
    """

    x0: float
    x1: float
    y: float
    thickness: float
    modes: list[tuple[float, float, float]]  # (frequency Hz, damping ratio, peak amplitude px)
    color: tuple[float, float, float] = (0.95, 0.62, 0.30)
    angle: float = 0.0
    support: str = "cantilever"

    def axes(self, xx: np.ndarray, yy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each pixel's (along, across) coordinates in px from the clamp, along and across the axis."""
        a = np.deg2rad(self.angle)
        ca, sa = np.cos(a), np.sin(a)
        return (xx - self.x0) * ca + (yy - self.y) * sa, -(xx - self.x0) * sa + (yy - self.y) * ca

    def shape(self, xx: np.ndarray, yy: np.ndarray, n: int) -> np.ndarray:
        """Mode ``n``'s displacement (H, W, 2) (x, y) per unit coordinate (1 at the tip or the antinode)."""
        length = self.x1 - self.x0
        u, v = self.axes(xx, yy)
        s = u / length
        if self.support == "string":
            w, axial = np.where((s >= 0) & (s <= 1), np.sin((n + 1) * np.pi * np.clip(s, 0, 1)), 0.0), 0.0 * s
        elif self.support == "cantilever":
            w, slope = cantilever_shape(s, n)
            axial = -v * slope / length  # Euler–Bernoulli kinematics: sections stay normal to the neutral axis
        else:
            raise ValueError(f"support: expected 'cantilever' or 'string', got {self.support!r}")
        a = np.deg2rad(self.angle)
        ca, sa = np.cos(a), np.sin(a)
        return np.stack([-sa * w + ca * axial, ca * w + sa * axial], -1).astype(np.float32)


@dataclass
class Machine:
    """A rigid block running at a steady speed, in pixels: centre (x, y), size w × h. Its unbalance
    drives it round an ellipse, x = ax·cos(2πft + θ), y = ay·cos(2πft + θ + phase): an operating
    deflection shape (φ = (ax, ay·e^{i·phase}) on the block) whose pixels are not in phase unless
    ``phase`` is 0 or 180°. θ is drawn from the scene's seed."""

    x: float
    y: float
    w: float
    h: float
    frequency: float
    amplitude: tuple[float, float]  # (ax, ay) px
    phase: float = 90.0  # degrees by which y leads x
    color: tuple[float, float, float] = (0.45, 0.60, 0.85)

    def alpha(self, xx: np.ndarray, yy: np.ndarray) -> np.ndarray:
        """Anti-aliased coverage at rest (1 inside, a ~1 px ramp at its edge)."""
        ax = np.clip(self.w / 2 + 0.5 - np.abs(xx - self.x), 0, 1)
        return ax * np.clip(self.h / 2 + 0.5 - np.abs(yy - self.y), 0, 1)


@dataclass
class SyntheticScene:
    """A rendered-on-demand synthetic plate and its ground truth.

    Attributes
    ----------
    width, height, frames : int
    fps : float
    bars : list of Bar
    frequencies, dampings : ndarray, shape (K,)
        Every mode of every bar, in the order of ``shapes``.
    shapes : ndarray of float32, shape (K, H, W, 2)
        Real mode shapes (x, y) in px per unit modal coordinate on every pixel their bar covers
        (its anti-aliased edge too), zero off it.
    owner : ndarray of int, shape (K,)
        Index of the bar each mode belongs to.
    q : ndarray, shape (frames, K)
        Modal coordinates of each frame (q[0] = 0: frame 0 is the rest state).
    mask : ndarray of float32, shape (H, W)
        1 on the bars (and machines) at rest, 0 elsewhere.
    machines : list of Machine
        Running machines, drawn over the bars; their truth is ``operating_frequencies`` (M,) and
        ``operating_shapes`` (M, H, W, 2) complex64: each moves as Re(φ·e^{2πift}) on its block
        (frame 0 is not at rest).
    """

    width: int
    height: int
    frames: int
    fps: float
    bars: list[Bar]
    noise: float
    seed: int
    excitation: str = "tap"
    #: a static vertical trunk the bars grow from: (x of its centre, width), px
    trunk: tuple[float, float] | None = None
    #: a textured disk moving up and down: (x, y, amplitude px, frequency Hz, radius px)
    hand: tuple[float, float, float, float, float] | None = None
    machines: list[Machine] = field(default_factory=list)
    frequencies: np.ndarray = field(init=False)
    dampings: np.ndarray = field(init=False)
    shapes: np.ndarray = field(init=False)
    owner: np.ndarray = field(init=False)
    q: np.ndarray = field(init=False)
    mask: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        h, w = self.height, self.width
        rng = np.random.default_rng(self.seed)
        yy, xx = np.mgrid[0:h, 0:w].astype(np.float64)
        self._bg = 0.5 + 0.09 * band_limited_texture((h, w), rng)
        self._bg_rgb = self._bg[:, :, None] * np.array((0.55, 0.70, 0.95), np.float32)
        if self.trunk is not None:
            tx, tw = self.trunk
            bark = (0.45 + 0.15 * band_limited_texture((h, w), rng))[:, :, None] * np.array((0.8, 0.55, 0.35))
            cover = np.clip(tw / 2 + 0.5 - np.abs(xx - tx), 0, 1)[:, :, None]
            self._bg_rgb = (cover * bark + (1 - cover) * self._bg_rgb).astype(np.float32)
        if self.hand is not None:
            self._hand_tex = ndi.spline_filter(0.55 + 0.25 * band_limited_texture((h, w), rng), order=3)
        self._layers, self._boxes = [], []
        freqs, damps, shapes, owner, amps = [], [], [], [], []
        mask = np.zeros((h, w), np.float32)
        bar_masks = []
        for bi, bar in enumerate(self.bars):
            for n, (f, xi, amp) in enumerate(bar.modes):
                shape = bar.shape(xx, yy, n)
                freqs.append(f)
                damps.append(xi)
                amps.append(amp)
                shapes.append(shape)
                owner.append(bi)
            tex = 0.5 + 0.2 * band_limited_texture((h, w), rng)
            alpha = _bar_alpha(xx, yy, bar)
            rows, cols = np.flatnonzero(alpha.any(axis=1)), np.flatnonzero(alpha.any(axis=0))
            self._boxes.append((rows[0], rows[-1] + 1, cols[0], cols[-1] + 1) if rows.size else (0, 0, 0, 0))
            bar_masks.append(alpha > 0)  # every pixel the bar covers, its anti-aliased edge too, moves with it
            mask = np.maximum(mask, (alpha > 0.5).astype(np.float32))
            self._layers.append(
                (ndi.spline_filter(tex, order=3), alpha.astype(np.float32), np.array(bar.color, np.float32))
            )
        self.frequencies = np.array(freqs)
        self.dampings = np.array(damps)
        self.owner = np.array(owner)
        self.mask = mask
        self.q = _modal_coordinates(
            self.frequencies, self.dampings, np.array(amps), self.frames, self.fps, self.excitation, rng
        )
        self.shapes = np.stack(shapes) if shapes else np.zeros((0, h, w, 2), np.float32)
        # ground truth lives on each mode's own bar
        for k, b in enumerate(self.owner):
            self.shapes[k] *= bar_masks[b][:, :, None]
        # the warp reads each bar's motion beyond its edge too (where its pixels move to)
        smooth = np.stack(shapes) if shapes else self.shapes
        self._fields = [smooth[self.owner == bi] for bi in range(len(self.bars))]
        self._machine_layers = []
        self.operating_frequencies = np.array([m.frequency for m in self.machines])
        self.operating_shapes = np.zeros((len(self.machines), h, w, 2), np.complex64)
        # machines from a stream of their own: scenes without one are as they always were
        mrng = np.random.default_rng((self.seed, 7))
        for i, m in enumerate(self.machines):
            alpha = m.alpha(xx, yy).astype(np.float32)
            tex = ndi.spline_filter(0.5 + 0.2 * band_limited_texture((h, w), mrng), order=3)
            theta = float(mrng.uniform(0, 2 * np.pi))
            phi = np.array([m.amplitude[0], m.amplitude[1] * np.exp(1j * np.deg2rad(m.phase))]) * np.exp(1j * theta)
            self.operating_shapes[i] = (alpha > 0)[:, :, None] * phi[None, None, :].astype(np.complex64)
            self._machine_layers.append((tex, alpha, np.array(m.color, np.float32), phi))
            self.mask = np.maximum(self.mask, (alpha > 0.5).astype(np.float32))

    def machine_offset(self, i: int, t: int) -> np.ndarray:
        """Displacement (x, y) of machine ``i`` at frame t, px."""
        phi = self._machine_layers[i][3]
        return np.real(phi * np.exp(2j * np.pi * self.machines[i].frequency * t / self.fps))

    def displacement(self, t: int) -> np.ndarray:
        """True displacement (2, H, W) at frame t on the bars (rest coordinates), zero elsewhere."""
        d = np.tensordot(self.q[t], self.shapes, axes=1)
        for i in range(len(self.machines)):
            on = np.abs(self.operating_shapes[i]).sum(-1) > 0
            d = d + on[:, :, None] * self.machine_offset(i, t)[None, None, :]
        return np.ascontiguousarray(d.transpose(2, 0, 1), np.float32)

    def render(self, t: int, rng: np.random.Generator | None = None) -> np.ndarray:
        """Frame t as RGB float32 (H, W, 3) in [0, 1], with sensor noise, before quantisation."""
        rng = np.random.default_rng((self.seed, t)) if rng is None else rng
        h, w = self.height, self.width
        img = self._bg_rgb.copy()
        for bi, (coef, alpha, color) in enumerate(self._layers):
            qv = self.q[t, self.owner == bi]
            field = np.tensordot(qv, self._fields[bi], axes=1)  # (H, W, 2) on rest coordinates
            if not field.shape[0]:
                field = np.zeros((h, w, 2), np.float32)
            # the rows and columns the bar can reach: its cover at rest, out by its largest displacement
            b0, b1, c0, c1 = self._boxes[bi]
            margin = int(np.ceil(np.abs(field[b0:b1, c0:c1]).max(initial=0.0) + 4))
            r0, r1 = max(0, b0 - margin), min(h, b1 + margin)
            c0, c1 = max(0, c0 - margin), min(w, c1 + margin)
            yy, xx = np.mgrid[r0:r1, c0:c1].astype(np.float64)
            X, Y = xx.copy(), yy.copy()
            for _ in range(3):  # solve x = X + D(X) for the rest position X of each output pixel
                dx = ndi.map_coordinates(field[:, :, 0], [Y, X], order=1, mode="nearest")
                dy = ndi.map_coordinates(field[:, :, 1], [Y, X], order=1, mode="nearest")
                X, Y = xx - dx, yy - dy
            tex = ndi.map_coordinates(coef, [Y, X], order=3, prefilter=False, mode="mirror")
            a = ndi.map_coordinates(alpha, [Y, X], order=1, mode="constant")
            region = img[r0:r1, c0:c1]
            img[r0:r1, c0:c1] = a[:, :, None] * (tex[:, :, None] * color) + (1 - a[:, :, None]) * region
        for i, (coef, alpha, color, _) in enumerate(self._machine_layers):
            dx, dy = self.machine_offset(i, t)
            m = self.machines[i]
            pad = int(np.ceil(max(abs(dx), abs(dy)) + 3))
            r0, r1 = max(0, int(m.y - m.h / 2) - pad), min(h, int(np.ceil(m.y + m.h / 2)) + pad + 1)
            c0, c1 = max(0, int(m.x - m.w / 2) - pad), min(w, int(np.ceil(m.x + m.w / 2)) + pad + 1)
            yy, xx = np.mgrid[r0:r1, c0:c1].astype(np.float64)
            tex = ndi.map_coordinates(coef, [yy - dy, xx - dx], order=3, prefilter=False, mode="mirror")
            a = ndi.map_coordinates(alpha, [yy - dy, xx - dx], order=1, mode="constant")
            region = img[r0:r1, c0:c1]
            img[r0:r1, c0:c1] = a[:, :, None] * (tex[:, :, None] * color) + (1 - a[:, :, None]) * region
        if self.hand is not None:
            img = self._draw_hand(img, t)
        if self.noise > 0:
            img = img + rng.normal(0.0, self.noise, img.shape)
        return np.clip(img, 0.0, 1.0).astype(np.float32)

    def hand_position(self, t: float) -> np.ndarray:
        """Centre (x, y) of the hand at frame t, px."""
        x, y, amp, freq, _ = self.hand
        return np.array([x, y + amp * np.sin(2 * np.pi * freq * t / self.fps)])

    def _draw_hand(self, img: np.ndarray, t: int) -> np.ndarray:
        cx, cy = self.hand_position(t)
        r = self.hand[4]
        y0, y1 = max(0, int(cy - r - 2)), min(self.height, int(cy + r + 3))
        x0, x1 = max(0, int(cx - r - 2)), min(self.width, int(cx + r + 3))
        yy, xx = np.mgrid[y0:y1, x0:x1].astype(np.float64)
        # the hand's texture moves with it: sample it at rest-relative coordinates (exact sub-pixel motion)
        x_rest, y_rest = self.hand[0], self.hand[1]
        tex = ndi.map_coordinates(
            self._hand_tex, [yy - cy + y_rest, xx - cx + x_rest], order=3, prefilter=False, mode="mirror"
        )
        a = np.clip(r + 0.5 - np.hypot(xx - cx, yy - cy), 0, 1)[:, :, None]
        skin = tex[:, :, None] * np.array((0.95, 0.75, 0.6), np.float32)
        img[y0:y1, x0:x1] = a * skin + (1 - a) * img[y0:y1, x0:x1]
        return img

    def render_u8(self, t: int) -> np.ndarray:
        """Frame t as 8-bit RGB, the way a camera would store it."""
        return np.rint(self.render(t) * 255).astype(np.uint8)


def _modal_coordinates(
    freqs: np.ndarray,
    damps: np.ndarray,
    amps: np.ndarray,
    frames: int,
    fps: float,
    excitation: str,
    rng: np.random.Generator,
) -> np.ndarray:
    """Modal coordinates (frames, K) starting at rest, each mode peaking at its amplitude.

    ``tap``: an impulse at frame 0 (the object is struck, as in the paper's Wireman) plus a weak
    ambient force; ``ambient``: broadband random forcing only (every mode a Lorentzian peak);
    ``kicks``: random impulses of random sign and size at random times (about one a second per mode,
    as wind gusts or footsteps give), over a weak broadband force: the periodogram's highest bin
    wanders, as it does in operational modal analysis.
    """
    k = len(freqs)
    if not k:
        return np.zeros((frames, 0))  # a still scene
    forces = rng.standard_normal((frames, k))
    if excitation == "tap":
        forces *= 0.02
        forces[0] += 1.0 / (1.0 / fps)  # unit impulse over the first step
    elif excitation == "kicks":
        forces *= 0.05
        kicks = rng.random((frames, k)) < 1.0 / fps
        forces += kicks * rng.standard_normal((frames, k)) * fps
        forces *= (2 * np.pi * freqs)[None, :]
    elif excitation != "ambient":
        raise ValueError(f"excitation: expected 'tap', 'ambient' or 'kicks', got {excitation!r}")
    if excitation == "tap":
        # scale the forcing of each mode so the impulse responses have comparable size
        forces *= (2 * np.pi * freqs)[None, :]
    q = simulate(freqs, damps, forces, 1.0 / fps)[:, :, 0]
    q /= np.maximum(np.abs(q).max(axis=0), 1e-30)
    return q * amps[None, :]


def _bar_alpha(xx: np.ndarray, yy: np.ndarray, bar: Bar) -> np.ndarray:
    """Anti-aliased coverage of a bar (1 inside, 0 outside, ~1 px ramp): a cantilever with a rounded
    free end, from 4 px behind its clamp; a string cut square at both ends."""
    half = bar.thickness / 2
    u, v = bar.axes(xx, yy)
    length = bar.x1 - bar.x0
    if bar.support == "string":
        ends = np.clip(0.5 + u, 0, 1) * np.clip(0.5 + length - u, 0, 1)
        return np.clip(0.5 - (np.abs(v) - half), 0.0, 1.0) * ends
    d = np.where(u > length, np.hypot(u - length, np.abs(v)) - half, np.abs(v) - half)
    cover = np.clip(0.5 - d, 0.0, 1.0)
    return np.where(u < -4, 0.0, cover)


def bar_scene(
    width: int = 384,
    height: int = 216,
    frames: int = 300,
    fps: float = 60.0,
    modes: list[tuple[float, float, float]] | None = None,
    noise: float = 0.004,
    seed: int = 1,
    excitation: str = "tap",
) -> SyntheticScene:
    """One horizontal cantilever bar across the frame.

    ``modes`` lists (frequency Hz, damping ratio, tip amplitude px) for the bar's first modes
    (at most four); the default rings at 2.5, 6.5 and 11 Hz.
    """
    modes = modes or [(2.5, 0.02, 0.8), (6.5, 0.015, 0.35), (11.0, 0.01, 0.15)]
    bar = Bar(x0=0.12 * width, x1=0.9 * width, y=0.5 * height, thickness=0.16 * height, modes=modes)
    return SyntheticScene(width, height, frames, fps, [bar], noise, seed, excitation)


def two_bar_scene(
    width: int = 320,
    height: int = 240,
    frames: int = 300,
    fps: float = 60.0,
    upper: tuple[float, float, float] = (3.0, 0.02, 0.6),
    lower: tuple[float, float, float] = (7.0, 0.02, 0.6),
    noise: float = 0.004,
    seed: int = 2,
    excitation: str = "tap",
) -> SyntheticScene:
    """Two bars, one above the other, each ringing in one mode at its own frequency."""
    bars = [
        Bar(0.1 * width, 0.85 * width, 0.3 * height, 0.14 * height, [upper]),
        Bar(0.1 * width, 0.85 * width, 0.72 * height, 0.14 * height, [lower], color=(0.5, 0.9, 0.45)),
    ]
    return SyntheticScene(width, height, frames, fps, bars, noise, seed, excitation)


def demo_scene() -> SyntheticScene:
    """The built-in demo plate: a bar struck once, ringing at 2.5, 6.5 and 11 Hz, 4 s at 60 fps."""
    return bar_scene(
        width=480,
        height=270,
        frames=240,
        fps=60.0,
        modes=[(2.5, 0.02, 0.9), (6.5, 0.015, 0.6), (11.0, 0.01, 0.45)],
        seed=7,
    )


def forcetree_scene(frames: int = 240, fps: float = 60.0, seed: int = 12) -> SyntheticScene:
    """A trunk with three branches (cantilevers at 2, 3.3 and 4.6 Hz) and, to its right, a hand moving
    up and down at 0.5 Hz: the ForceTree example's plate."""
    w, h = 480, 270
    trunk_x, trunk_w = 70.0, 22.0
    branches = [
        Bar(trunk_x, 300, 70, 12, [(2.0, 0.03, 0.8)], color=(0.45, 0.75, 0.35)),
        Bar(trunk_x, 270, 135, 12, [(3.3, 0.03, 0.7)], color=(0.40, 0.70, 0.30)),
        Bar(trunk_x, 240, 200, 12, [(4.6, 0.03, 0.6)], color=(0.50, 0.80, 0.40)),
    ]
    return SyntheticScene(
        w, h, frames, fps, branches, 0.004, seed, "tap", trunk=(trunk_x, trunk_w), hand=(400.0, 135.0, 40.0, 0.5, 22.0)
    )


def ambient_bar_scene(frames: int = 540, fps: float = 60.0, seed: int = 21) -> SyntheticScene:
    """A bar kicked at random (ambient excitation) in three bending modes of very different size:
    2.2 Hz at 1 px, 6.1 Hz at 0.3 px and 10.8 Hz at 0.15 px at the tip, 9 s at 60 fps."""
    modes = [(2.2, 0.01, 1.0), (6.1, 0.006, 0.3), (10.8, 0.004, 0.2)]
    bar = Bar(x0=0.1 * 384, x1=0.88 * 384, y=0.45 * 216, thickness=0.15 * 216, modes=modes)
    return SyntheticScene(384, 216, frames, fps, [bar], 0.004, seed, "kicks")


def padded_mask(scene: SyntheticScene, pad: int) -> np.ndarray:
    """The scene's mask grown by ``pad`` px all round (float32, 0 or 1): a mask drawn generously."""
    return grown(scene.mask, pad)


def grown(cover: np.ndarray, pad: int) -> np.ndarray:
    """Where ``cover`` (H, W) is over one half, grown by ``pad`` px all round (a disk): float32 0 or 1."""
    size = 2 * int(pad) + 1
    disk = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size))
    return cv2.dilate((cover > 0.5).astype(np.uint8), disk).astype(np.float32)


def coverage(scene: SyntheticScene) -> list[np.ndarray]:
    """Each object's coverage at rest, float32 (H, W) in [0, 1] (1 inside, a ~1 px ramp at its edge):
    the bars, then the machines."""
    return [alpha for _, alpha, _ in scene._layers] + [alpha for _, alpha, _, _ in scene._machine_layers]


def ambient_two_bar_scene(frames: int = 600, fps: float = 60.0, seed: int = 22) -> SyntheticScene:
    """Two independent bars kicked at random, 10 s at 60 fps: the upper one rings at 1.9 Hz (1.6 px at
    the tip) and 5.3 Hz (0.3 px), the shorter lower one at 2.6 Hz with 0.12 px, 20 dB under its
    neighbour in frequency."""
    w, h = 320, 240
    bars = [
        Bar(0.08 * w, 0.9 * w, 0.3 * h, 0.13 * h, [(1.9, 0.01, 1.6), (5.3, 0.006, 0.3)]),
        Bar(0.08 * w, 0.7 * w, 0.72 * h, 0.13 * h, [(2.6, 0.01, 0.2)], color=(0.5, 0.9, 0.45)),
    ]
    return SyntheticScene(w, h, frames, fps, bars, 0.004, seed, "kicks")


def string_scene(frames: int = 480, fps: float = 60.0, seed: int = 3) -> SyntheticScene:
    """Three thin bright strings (3 px) across a textured background, each kicked at random in one mode
    of its own (3.1, 4.7 and 7.3 Hz, 0.8 px at the free end), 8 s at 60 fps: structures a few pixels
    wide, whose motion is only seen across them."""
    w, h = 320, 200
    strings = [
        Bar(0.05 * w, 0.95 * w, y, 3.0, [(f, 0.01, 0.8)], color=(1.6, 1.55, 1.4))
        for y, f in ((60, 3.1), (100, 4.7), (140, 7.3))
    ]
    return SyntheticScene(w, h, frames, fps, strings, 0.004, seed, "kicks")


def beam_in_wide_mask_scene(frames: int = 480, fps: float = 60.0, seed: int = 1) -> SyntheticScene:
    """A 16 px beam kicked at random in three bending modes (2.3, 6.4 and 12.1 Hz at 1, 0.35 and 0.2 px
    at the tip) over a textured background, 8 s at 60 fps: analysed in a mask much wider than it
    (:func:`padded_mask`)."""
    w, h = 320, 200
    beam = Bar(0.1 * w, 0.88 * w, 0.5 * h, 16, [(2.3, 0.012, 1.0), (6.4, 0.008, 0.35), (12.1, 0.006, 0.2)])
    return SyntheticScene(w, h, frames, fps, [beam], 0.004, seed, "kicks")


def close_pair_scene(frames: int = 900, fps: float = 60.0, seed: int = 4, apart: float = 0.02) -> SyntheticScene:
    """Two like beams, one above the other, kicked at random, whose fundamentals are ``apart`` (2 %)
    from each other (2.0 and 2.04 Hz, 1 px at the tip), 15 s at 60 fps: the paper's "dinos" case,
    two objects with nearly the same spectrum."""
    w, h = 320, 240
    beams = [
        Bar(0.08 * w, 0.9 * w, 0.3 * h, 0.13 * h, [(2.0, 0.008, 1.0)]),
        Bar(0.08 * w, 0.9 * w, 0.72 * h, 0.13 * h, [(2.0 * (1 + apart), 0.008, 1.0)], color=(0.5, 0.9, 0.45)),
    ]
    return SyntheticScene(w, h, frames, fps, beams, 0.004, seed, "kicks")


def machine_scene(frames: int = 360, fps: float = 60.0, seed: int = 5) -> SyntheticScene:
    """A cantilever kicked at random (2.7 Hz, 1 px at the tip) beside a running machine: a 44×36 px
    block whirling at 11.3 Hz on an ellipse of 0.6 × 0.45 px, y 90° behind x (its pixels out of
    phase: an operating shape, as a compressor's), 6 s at 60 fps."""
    w, h = 320, 200
    beam = Bar(0.06 * w, 0.55 * w, 0.3 * h, 0.1 * h, [(2.7, 0.01, 1.0)])
    machine = Machine(0.78 * w, 0.68 * h, 44, 36, 11.3, (0.6, 0.45), -90.0, color=(0.9, 0.5, 0.3))
    return SyntheticScene(w, h, frames, fps, [beam], 0.004, seed, "kicks", machines=[machine])
