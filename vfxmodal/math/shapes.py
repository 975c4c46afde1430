"""Operations on complex mode shapes (H, W, 2) or (2, N): rotation, normalisation and comparison."""

from __future__ import annotations

import numpy as np


def rotate_to_real(shape: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
    """Rotate a complex mode shape so its dominant axis in the complex plane is real (paper §4.3).

    θ = −½·arg Σ φ² over the mask (both components); the sign is then fixed so that the
    largest-magnitude coefficient has a positive real part.

    Parameters
    ----------
    shape : ndarray of complex, shape (H, W, 2)
    mask : ndarray, shape (H, W), optional
    """
    sel = shape if mask is None else shape[mask > 0.5]
    theta = -0.5 * np.angle(np.sum(sel.astype(np.complex128) ** 2))
    out = shape * np.complex64(np.exp(1j * theta))
    sel = out if mask is None else out[mask > 0.5]
    if sel.size and sel.reshape(-1)[np.argmax(np.abs(sel))].real < 0:
        out = -out
    return out.astype(np.complex64)


def normalize_shape(shape: np.ndarray, mask: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """Scale a shape so that max |φ| inside the mask is 1 px; returns (shape, the scale applied)."""
    mag = np.sqrt((np.abs(shape) ** 2).sum(axis=-1))
    peak = float((mag if mask is None else mag[mask > 0.5]).max(initial=0.0))
    if peak <= 0:
        return shape, 1.0
    return (shape / np.float32(peak)).astype(np.complex64), 1.0 / peak


def mac(a: np.ndarray, b: np.ndarray) -> float:
    """Modal assurance criterion |aᴴb|² / (|a|²|b|²) between two (complex) shapes, in [0, 1]."""
    a = a.reshape(-1).astype(np.complex128)
    b = b.reshape(-1).astype(np.complex128)
    den = np.vdot(a, a).real * np.vdot(b, b).real
    return float(np.abs(np.vdot(a, b)) ** 2 / den) if den > 0 else 0.0


def phase_collinearity(shape: np.ndarray) -> float:
    """Modal phase collinearity (MPC) of a complex shape, in [0, 1].

    1 when every coefficient has the same phase up to sign (a standing mode: all points reach their
    extremes together), near 0 for coefficients of random phase (noise). It is ((λ₁ − λ₂)/(λ₁ + λ₂))²
    of the 2×2 covariance of the real and imaginary parts (Pappa, Elliott & Schenk 1993).

    References
    ----------
    Pappa, R. S., Elliott, K. B. & Schenk, A. (1993). Consistent-mode indicator for the eigensystem
    realization algorithm. Journal of Guidance, Control, and Dynamics 16(5), 852–858.
    https://doi.org/10.2514/3.21092
    """
    z = shape.reshape(-1).astype(np.complex128)
    sxx, syy, sxy = float((z.real**2).sum()), float((z.imag**2).sum()), float((z.real * z.imag).sum())
    total = sxx + syy
    if total <= 0:
        return 0.0
    return float((np.hypot(sxx - syy, 2 * sxy) / total) ** 2)
