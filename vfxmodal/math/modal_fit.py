"""Frequency and damping of a mode from a model of its motion over time (operational modal analysis).

The highest bin of a periodogram is a poor frequency estimate for an object kicked at random: the
peak wanders by up to its own width between clips, and a half-power width is only measurable when
the peak is several bins wide. Here each selected mode's **modal coordinate** q(t) is first
separated from the others with a modal filter (the least-squares projection of every frame's
displacement on the selected shapes), then band-limited around the mode and read as a damped
complex exponential:

* its **pole**: between kicks a mode rings freely, z(t + h) = λ·z(t) with λ = exp((−σ + iω_d)h) for the
  analytic (one-sided) band-limited signal z; the least-squares λ over the clip gives ω_d = arg λ / h,
  and a jackknife over eight stretches of the clip gives its uncertainty (it grows with the number of
  random kicks, which is what limits any estimate on ambient footage);
* the **damping** σ = ζω comes from the decay of the envelope |z(t)| when the clip is a free decay
  (a struck object: the log-envelope falls on a straight line), otherwise from the decay of the
  correlation function R(τ) = E[z(t + τ) z*(t)], which for a mode driven by broadband forces is
  A·exp((−σ + iω_d)τ) (the natural excitation technique, James, Carne & Lauffer 1995).

Both are least-squares lines whose standard errors, inflated by the correlation length of the
band-limited signal, are the reported uncertainties. Under random excitation the damping's error is
never taken below the statistical limit of a clip of duration T holding σT independent decays,
√(2σ/T). A damping whose decay is not measurably
different from none over the clip is reported as an upper bound (``resolved = False``).

References
----------
James, G. H., Carne, T. G. & Lauffer, J. P. (1995). The natural excitation technique (NExT) for modal
parameter extraction from operating structures. Modal Analysis 10(4), 260–277.
Brincker, R. & Ventura, C. (2015). Introduction to Operational Modal Analysis. Wiley.
https://doi.org/10.1002/9781118535141
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.fft

from vfxmodal.math.spectra import frame_blocks

#: envelope straightness (R² of the log-envelope line) above which a clip is read as a free decay
FREE_DECAY_R2 = 0.8


@dataclass
class ModalFit:
    """Result of :func:`fit_mode`.

    Attributes
    ----------
    frequency, frequency_error : float
        Undamped natural frequency √(ω_d² + σ²)/2π and its standard error, Hz.
    damping, damping_error : float
        Damping ratio ζ = σ/ω and its standard error; an upper bound (ζ + 2·error) when unresolved.
    damping_resolved : bool
    method : str
        ``"free decay"`` or ``"correlation"``: where the damping came from.
    """

    frequency: float
    frequency_error: float
    damping: float
    damping_error: float
    damping_resolved: bool
    method: str


def modal_coordinates(volume: np.ndarray, shapes: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Least-squares modal coordinates of every frame: q(t) = (ΨᵀWΨ)⁻¹ΨᵀW u(t).

    Parameters
    ----------
    volume : ndarray or DiskVolume of float32, shape (T, ...)
        Displacements of every frame (M values each: all components of all pixels), px; read a
        block of frames at a time.
    shapes : ndarray of float, shape (K, M)
        Real mode shapes.
    weights : ndarray, shape (M,)
        Confidence of each value.

    Returns
    -------
    q : ndarray of float64, shape (T, K)
    """
    wp = (shapes * weights[None]).astype(np.float32)  # (K, M)
    gram = wp.astype(np.float64) @ shapes.T.astype(np.float64)
    gram += np.eye(len(gram)) * 1e-9 * max(float(np.trace(gram)), 1e-30)
    proj = np.empty((volume.shape[0], len(wp)), np.float32)
    for start, block in frame_blocks(volume):
        proj[start : start + len(block)] = block @ wp.T  # (n, K)
    return np.linalg.solve(gram, proj.T.astype(np.float64)).T


def _line(x: np.ndarray, y: np.ndarray, w: np.ndarray, corr: float) -> tuple[float, float, float, float]:
    """Weighted least-squares line y = a + b·x: (a, b, standard error of b, R²); the error is inflated
    by √corr for residuals correlated over ``corr`` samples."""
    sw = w.sum()
    xm, ym = (w * x).sum() / sw, (w * y).sum() / sw
    sxx = (w * (x - xm) ** 2).sum()
    b = (w * (x - xm) * (y - ym)).sum() / sxx
    a = ym - b * xm
    res = y - a - b * x
    n = len(x)
    dof = max(1.0, n / max(corr, 1.0) - 2)
    se = float(np.sqrt((w * res**2).sum() / sw * n / max(corr, 1.0) / dof / (sxx / sw * n / max(corr, 1.0))))
    sst = (w * (y - ym) ** 2).sum()
    r2 = float(1 - (w * res**2).sum() / sst) if sst > 0 else 0.0
    return float(a), float(b), se, r2


def _band(q: np.ndarray, fps: float, frequency: float, half_band: float):
    """The analytic, band-limited signal of ``q`` around ``frequency`` (see :func:`band_limited`), with
    the zero-padded spectrum, the band's gains and the padded length."""
    t = len(q)
    q = np.asarray(q, np.float64) - float(np.mean(q))
    n = scipy.fft.next_fast_len(2 * t)
    spec = scipy.fft.rfft(q, n)
    f = np.fft.rfftfreq(n, 1.0 / fps)
    dist = np.abs(f - frequency)
    band = np.clip((1.5 * half_band - dist) / (0.5 * half_band), 0.0, 1.0)
    band = 0.5 - 0.5 * np.cos(np.pi * band)  # flat within ±half_band, raised-cosine edges
    one_sided = np.zeros(n, complex)
    one_sided[: len(f)] = spec * band
    return scipy.fft.ifft(one_sided)[:t] * 2, spec, band, n


def band_limited(q: np.ndarray, fps: float, frequency: float, half_band: float) -> np.ndarray:
    """A mode's motion over time as an analytic signal z (T,) complex: ``q`` (T,) with its mean
    removed, kept within ±``half_band`` Hz of ``frequency`` (raised-cosine edges out to 1.5×) and its
    negative frequencies dropped, so that Re z ≈ q in that band and |z| is its envelope."""
    return _band(q, fps, frequency, half_band)[0]


def fit_mode(q: np.ndarray, fps: float, frequency: float, half_band: float) -> ModalFit | None:
    """Frequency and damping of one mode from its modal coordinate (see :func:`_fit_once`); the band is
    centred again on the first estimate, so that the starting bin does not pull the result.

    The band is at most half the frequency wide on each side (and at least 2 bins), so that with its
    raised-cosine edges out to 1.5× it stays clear of DC: for a mode under ten cycles in the clip a
    band reaching DC took in the drift and the mode's own negative-frequency image, which pull the
    pole low (a free decay of 3.6 cycles at 0.455 Hz read 2.0 % low, now 0.03 %)."""

    def once(f: float) -> ModalFit | None:
        return _fit_once(q, fps, f, min(half_band, max(0.5 * f, 2 * fps / len(q))))

    first = once(frequency)
    if first is None:
        return None
    return once(first.frequency) or first


def _fit_once(q: np.ndarray, fps: float, frequency: float, half_band: float) -> ModalFit | None:
    """Frequency and damping of one mode from its modal coordinate.

    Parameters
    ----------
    q : ndarray, shape (T,)
        Modal coordinate of every frame.
    fps : float
        Capture frame rate, Hz.
    frequency : float
        Starting estimate (the peak's bin), Hz.
    half_band : float
        Half-width of the band kept around it, Hz (narrower than the distance to the next mode).

    Returns
    -------
    ModalFit, or None when the band-limited signal is too short or too flat to fit.
    """
    t = len(q)
    z, spec, band, n = _band(q, fps, frequency, half_band)
    f = np.fft.rfftfreq(n, 1.0 / fps)
    corr_full = np.zeros(n, complex)
    corr_full[: len(f)] = np.abs(spec) ** 2 * band**2
    r = scipy.fft.ifft(corr_full)[:t] / (t - np.arange(t))  # unbiased correlation estimate
    corr_len = fps / (2 * half_band)  # samples over which band-limited residuals stay correlated
    lag0 = int(np.ceil(corr_len))
    top = t // 2
    if top - lag0 < 8:
        return None
    mag = np.abs(r)
    ref = mag[lag0]
    if not ref > 0:
        return None
    below = np.flatnonzero(mag[lag0:top] < 0.25 * ref)
    lag1 = lag0 + (int(below[0]) if below.size else top - lag0)
    lag1 = max(lag1, min(top, lag0 + max(8, int(np.ceil(2 * fps / frequency)))))
    lags = np.arange(lag0, lag1)
    w = mag[lags] ** 2
    # the pole: z[t+1] ≈ λ z[t] with λ = exp((−σ + iω_d)/fps), in least squares over the clip (away from
    # the band-pass filter's edge transients); a kick only perturbs the few samples around it
    edge = lag0
    zz = z[edge : t - edge]
    if len(zz) < 16:
        return None
    prod = zz[1:] * np.conj(zz[:-1])
    omega_d = float(np.angle(prod.sum())) * fps
    # jackknife over 8 stretches of the clip: the spread of the pole's phase is its uncertainty
    parts = np.array_split(prod, 8)
    sums = np.array([p.sum() for p in parts])
    loo = np.angle(sums.sum() - sums) * fps
    # × 1.35: eight stretches give a noisy spread; calibrated so that on simulated kicked modes the
    # error divided by the reported uncertainty has a standard deviation of 1
    slope_se = 1.35 * float(np.sqrt(7 / 8 * ((loo - loo.mean()) ** 2).sum()))
    if not omega_d > 0 or abs(omega_d / (2 * np.pi) - frequency) > 1.5 * half_band:
        return None

    # damping: the envelope's decay for a free decay, the correlation's otherwise
    env = np.abs(z[edge : t - edge])
    method = "correlation"
    sigma, sigma_se = np.nan, np.nan
    if len(env) > 8 and env.max() > 0:
        # from the envelope's peak (a strike) until it meets the noise it decays into
        start = int(np.argmax(env))
        tail = float(np.median(env[-max(4, len(env) // 10) :]))
        level = max(0.05 * env.max(), 2 * tail) if 2 * tail < 0.5 * env.max() else 0.05 * env.max()
        keep = (env > level) & (np.arange(len(env)) >= start)
        below = np.flatnonzero(~keep[start:])
        if below.size:
            keep[start + below[0] :] = False
        tt = (np.arange(edge, t - edge) / fps)[keep]
        if keep.sum() > 8:
            _, b, se, r2 = _line(tt, np.log(env[keep]), np.ones(keep.sum()), corr_len)
            if r2 >= FREE_DECAY_R2 and b < 0:
                sigma, sigma_se, method = -b, se, "free decay"
    if method == "correlation":
        _, b, se, _ = _line(lags / fps, np.log(np.maximum(mag[lags], 1e-300)), w, corr_len)
        sigma, sigma_se = -b, se
    omega = float(np.hypot(omega_d, max(sigma, 0.0)))
    span = (lags[-1] - lags[0]) / fps if method == "correlation" else (t - 2 * edge) / fps
    if method == "correlation":
        # a randomly excited mode's phase diffuses at a rate ~σ: over a clip of duration T no estimator
        # does better than these (the clip holds only σT independent decays)
        duration = t / fps
        rate = max(sigma, 1.0 / duration)
        sigma_se = max(sigma_se, float(np.sqrt(2 * rate / duration)))
    resolved = bool(sigma > 3 * sigma_se and sigma * span >= 0.1)
    zeta_se = float(sigma_se / omega)
    zeta = float(max(sigma, 0.0) / omega) if resolved else float(max(sigma, 0.0) / omega + 2 * zeta_se)
    return ModalFit(omega / (2 * np.pi), float(slope_se / (2 * np.pi)), zeta, zeta_se, resolved, method)
