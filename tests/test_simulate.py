import numpy as np

from vfxmodal.math.simulate import simulate, step_matrices


def test_exact_step_is_stable_and_decays_as_theory_where_euler_diverges():
    """ω·h = 0.5 ≫ 2ξ = 0.004: the paper's Eq. 13 diverges; the exact step decays as e^(−2ξωt)."""
    f, xi = 10.0, 0.002
    w = 2 * np.pi * f
    h = 0.5 / w
    periods = 100
    steps = int(periods / (f * h))
    q = simulate(np.array([f]), np.array([xi]), np.zeros((steps, 1)), h, state=np.array([[1.0, 0.0]]))[:, 0]
    t = np.arange(steps) * h
    energy = 0.5 * q[:, 1] ** 2 + 0.5 * w**2 * q[:, 0] ** 2
    # the energy of a damped oscillator oscillates around the envelope; compare period by period
    per = int(round(1 / (f * h)))
    mean_e = energy[: per * (steps // per)].reshape(-1, per).mean(1)
    mean_t = t[: per * (steps // per)].reshape(-1, per).mean(1)
    assert np.allclose(mean_e / mean_e[0], np.exp(-2 * xi * w * (mean_t - mean_t[0])), rtol=0.01)
    # explicit Euler (Eq. 13) at the same step grows without bound
    euler = np.array([[1.0, h], [-(w**2) * h, 1 - 2 * xi * w * h]])
    assert np.max(np.abs(np.linalg.eigvals(euler))) > 1.0


def test_step_matches_the_analytic_impulse_response():
    """A unit impulse (force 1/h over one step) gives h(t) = e^(−ξωt) sin(ω_d t) / (m ω_d), Eq. 7."""
    f, xi, m, h = 3.0, 0.05, 2.0, 1e-4
    a, b = step_matrices(f, xi, h, mass=m)
    w = 2 * np.pi * f
    wd = w * np.sqrt(1 - xi**2)
    y = b / h  # state after the impulse step, at t = h
    q = []
    for _ in range(5000):
        q.append(y[0])
        y = a @ y
    t = h * np.arange(1, 5001) - h / 2  # the impulse acts at the middle of its step
    expected = np.exp(-xi * w * t) * np.sin(wd * t) / (m * wd)
    assert np.abs(np.array(q) - expected).max() < 1e-3 * np.abs(expected).max()
