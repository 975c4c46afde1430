"""Modal dynamics: one damped oscillator per mode (paper Eq. 5), integrated exactly.

The paper's Eq. 13 is explicit Euler and diverges unless ω·h < 2ξ. Here each step applies the
exact discrete solution of Eq. 5 for a force held constant over the step (zero-order hold), so the
simulation is stable and exact at any frame rate.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from vfxmodal.values import ForceSource, Trajectory


def step_matrices(frequency: float, damping: float, h: float, mass: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Exact one-step transition of q̈ + 2ξωq̇ + ω²q = f/m over a time step h.

    Parameters
    ----------
    frequency : float
        Undamped natural frequency in Hz (ω = 2π·frequency).
    damping : float
        Damping ratio ξ >= 0.
    h : float
        Time step in seconds.
    mass : float
        Modal mass.

    Returns
    -------
    a : ndarray, shape (2, 2)
        State transition: y[n+1] = a @ y[n] + b * f[n], with y = [q, q̇].
    b : ndarray, shape (2,)
        Response to a unit force held over the step.

    Notes
    -----
    The closed form of the augmented matrix exponential exp([[A, B], [0, 0]]·h), equal to
    ``scipy.linalg.expm``'s to 5e-15 of the transition and 1.6e-13 of the force response
    (tests/test_simulate.py), without importing scipy.linalg for it: with σ = ξω and
    β² = ω²(1 − ξ²), e^{Ah} = e^{−σh}[[C + σS, S], [−ω²S, C − σS]], C = cos βh and
    S = sin(βh)/β (cosh and sinh when overdamped, 1 and h when critically damped), and the
    zero-order hold's response is b = [(1 − a₀₀)/ω², a₀₁]/m (its series where ωh < 10⁻³).
    """
    w = 2 * np.pi * frequency
    sigma = damping * w
    beta2 = w * w * (1.0 - damping * damping)
    decay = np.exp(-sigma * h)
    x = np.sqrt(abs(beta2)) * h
    if beta2 >= 0:  # under- or critically damped
        ec, es = decay * np.cos(x), decay * h * (np.sin(x) / x if x else 1.0)  # e^{-σh}·C, e^{-σh}·S
        one_minus_ec = -np.expm1(-sigma * h) + decay * 2 * np.sin(x / 2) ** 2  # 1 − e^{-σh}C, no cancellation
    elif x < 1:  # overdamped, near critical
        ec, es = decay * np.cosh(x), decay * h * np.sinh(x) / x
        one_minus_ec = -np.expm1(-sigma * h) - decay * 2 * np.sinh(x / 2) ** 2
    else:  # overdamped: the real roots −σ ± β as exponentials (no cosh overflow); e^{-σh}C < 0.57: no cancellation
        beta = x / h
        e1, e2 = np.exp((beta - sigma) * h), np.exp(-(beta + sigma) * h)
        ec, es = 0.5 * (e1 + e2), 0.5 * (e1 - e2) / beta
        one_minus_ec = 1.0 - ec
    a = np.array([[ec + sigma * es, es], [-w * w * es, ec - sigma * es]])
    if (sigma + w) * h > 1e-3:
        b0 = (one_minus_ec - sigma * es) / (w * w)  # (1 − a₀₀)/ω²
    else:  # 1 − a₀₀ cancels: the response's series, h²/2 − σh³/3 + (4σ² − ω²)h⁴/24 (next term ~1e-10)
        b0 = h * h / 2 - sigma * h**3 / 3 + (4 * sigma * sigma - w * w) * h**4 / 24
    return a, np.array([b0, es]) / mass


def simulate(
    frequencies: np.ndarray,
    dampings: np.ndarray,
    forces: np.ndarray,
    h: float,
    state: np.ndarray | None = None,
    masses: np.ndarray | None = None,
) -> np.ndarray:
    """Integrate independent modal oscillators under given modal forces.

    Parameters
    ----------
    frequencies, dampings : ndarray, shape (K,)
        Natural frequencies (Hz) and damping ratios.
    forces : ndarray, shape (T, K)
        Modal force of each mode, held constant over each step.
    h : float
        Step in seconds.
    state : ndarray, shape (K, 2), optional
        Initial [q, q̇] per mode (zero by default).
    masses : ndarray, shape (K,), optional
        Modal masses (1 by default).

    Returns
    -------
    q : ndarray, shape (T, K, 2)
        State [q, q̇] at the start of each step (q[0] is the initial state).
    """
    k = len(frequencies)
    step = Stepper(frequencies, dampings, h, np.ones(k) if masses is None else masses)
    y = np.zeros((k, 2)) if state is None else np.array(state, float)
    out = np.empty((len(forces), k, 2))
    for n, f in enumerate(forces):
        out[n] = y
        y = step(y, f)
    return out


class Stepper:
    """One exact step of K independent oscillators (:func:`step_matrices`): the one integrator.

    ``Stepper(frequencies, dampings, h, masses)(y, force)`` advances the state y, shape (K, 2)
    ([q, q̇] per mode), by h seconds under modal forces held constant over the step, shape (K,).
    """

    def __init__(self, frequencies: np.ndarray, dampings: np.ndarray, h: float, masses: np.ndarray) -> None:
        mats = [step_matrices(frequencies[i], dampings[i], h, masses[i]) for i in range(len(frequencies))]
        self.a = np.stack([m[0] for m in mats])  # (K, 2, 2)
        self.b = np.stack([m[1] for m in mats])  # (K, 2)

    def __call__(self, y: np.ndarray, force: np.ndarray) -> np.ndarray:
        return np.einsum("kij,kj->ki", self.a, y) + self.b * np.asarray(force)[:, None]


# --- forces and direct manipulation (paper §4.5) ----------------------------------------------


def run(
    frequencies: np.ndarray,
    dampings: np.ndarray,
    shape_at: Callable[[np.ndarray], np.ndarray],
    sources: list[ForceSource],
    frames: list[int],
    h: float,
    masses: np.ndarray | None = None,
    time_scale: float = 1.0,
) -> Trajectory:
    """Simulate the modes under the sources over consecutive shot frames.

    Parameters
    ----------
    frequencies, dampings : ndarray, shape (K,)
        Damped natural frequencies (Hz, as measured) and damping ratios.
    shape_at : callable
        ``shape_at(point)`` → complex (K, 2): the mode shapes at a point (x, y) in px.
    sources : list of ForceSource
    frames : list of int
        Shot frames, one step of ``h`` seconds apart.
    h : float
        Simulated seconds per frame (time scale / playback fps).
    masses : ndarray, shape (K,), optional
    time_scale : float
        Simulated seconds per second of playback: strengths given per playback second (a followed
        track's velocity) are divided by it, so every quantity is in simulated seconds.
    """
    k = len(frequencies)
    masses = np.ones(k) if masses is None else np.asarray(masses, float)
    dampings = np.clip(np.asarray(dampings, float), 0.0, 0.999)
    f_undamped = np.asarray(frequencies, float) / np.sqrt(1 - dampings**2)
    omega = 2 * np.pi * f_undamped
    step = Stepper(f_undamped, dampings, h, masses)
    y = np.zeros((k, 2))
    out = np.empty((len(frames), k, 2))
    for n, frame in enumerate(frames):
        force = np.zeros(k)
        for src in sources:
            d = np.asarray(src.direction(frame), float)
            norm = np.hypot(*d)
            if norm == 0:
                continue
            c = shape_at(np.asarray(src.point(frame), float)) @ (d / norm)  # dᵀφᵢ(p), complex (K,)
            s = float(src.strength(frame))
            if src.per_playback_second:
                s /= time_scale
            if src.kind == "force":
                if (not src.at or frame >= src.at[0]) and (src.release is None or frame < src.release):
                    if src.units == "px":  # the static deflection along d at p: Σ cᵢ² / (mᵢ ωᵢ²) per unit force
                        compliance = float(np.sum(c.real**2 / (masses * omega**2)))
                        s = s / compliance if compliance > 0 else 0.0
                    force += s * c.real
            elif src.kind == "impulse" and frame in src.at:
                y[:, 1] += s * c.real / masses
            elif src.kind == "pull" and src.at and src.at[0] <= frame and (src.release is None or frame < src.release):
                y = _pulled_state(c, s, omega, src.maximize)
        out[n] = y
        y = step(y, force)
    return Trajectory(list(frames), out, omega)


def _pulled_state(c: np.ndarray, amount: float, omega: np.ndarray, maximize: str) -> np.ndarray:
    """State that moves the point by ``amount`` px (or px/s) along d, phases set by Eq. 16/17."""
    if maximize == "velocity":
        beta = amount / max(float(np.sum(omega * np.abs(c) ** 2)), 1e-30)
        q = -1j * beta * np.conj(c)  # Arg(q) = −Arg(dᵀφ) − π/2 in the paper's sign convention for q
    else:
        beta = amount / max(float(np.sum(np.abs(c) ** 2)), 1e-30)
        q = beta * np.conj(c)  # Arg(q) = −Arg(dᵀφ): maximum displacement
    return np.stack([q.real, -omega * q.imag], axis=1)
