import numpy as np
import pytest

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


def test_step_is_the_augmented_matrix_exponential():
    """The closed form equals scipy.linalg.expm of [[A, B], [0, 0]]·h from nearly still to near Nyquist,
    under-, critically and overdamped (measured: 2.5e-15 of the transition, 1.6e-13 of the force
    response, the reference's own error included)."""
    import itertools

    import scipy.linalg

    worst_a = worst_b = 0.0
    for f, xi, h, m in itertools.product(
        [1e-4, 0.003, 0.2, 2.5, 64.0, 410.0, 2000.0],
        [0.0, 1e-4, 0.02, 0.5, 0.999999, 1.0, 1.000001, 1.01, 3.0, 10.0],
        [1 / 24, 1 / 1000, 1 / 20000],
        [1.0, 2.0],
    ):
        if f >= 0.5 / h:
            continue
        w = 2 * np.pi * f
        aug = np.zeros((3, 3))
        aug[:2, :2] = [[0.0, 1.0], [-(w**2), -2 * xi * w]]
        aug[1, 2] = 1 / m
        e = scipy.linalg.expm(aug * h)
        a, b = step_matrices(f, xi, h, mass=m)
        worst_a = max(worst_a, float(np.abs(a - e[:2, :2]).max() / np.abs(e[:2, :2]).max()))
        worst_b = max(worst_b, float(np.abs(b - e[:2, 2]).max() / np.abs(e[:2, 2]).max()))
    assert worst_a < 1e-14 and worst_b < 4e-13, (worst_a, worst_b)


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


def test_a_force_in_px_sags_any_object_by_that_much():
    """units px: the same strength gives the same static deflection on a 2.5 Hz bar and a 64 Hz fork."""
    from vfxmodal.math.curves import Curve
    from vfxmodal.math.simulate import run
    from vfxmodal.values import ForceSource

    rng = np.random.default_rng(3)
    for freqs in ([2.5, 6.5, 11.0], [64.0, 410.0]):
        k = len(freqs)
        phi = (rng.normal(size=(k, 2)) + 1j * rng.normal(size=(k, 2))) * 0.5
        src = ForceSource(
            "force", Curve.constant([10.0, 20.0]), Curve.constant([0.6, 0.8]), Curve.constant(3.0), units="px"
        )
        fps = 40 * max(freqs)
        frames = list(range(int(fps * 60 / freqs[0])))  # 60 periods of the lowest mode: settled
        traj = run(np.array(freqs), np.full(k, 0.2), lambda p, phi=phi: phi, [src], frames, 1 / fps)
        q = traj.q(frames[-1])
        sag = (phi * q[:, None]).real.sum(axis=0) @ np.array([0.6, 0.8])
        assert sag == pytest.approx(3.0, rel=1e-3), (freqs, sag)


def test_a_followed_velocity_is_converted_to_simulated_seconds():
    """A track's px per playback second is 1/time_scale as many px per simulated second."""
    from vfxmodal.math.curves import Curve
    from vfxmodal.math.simulate import run
    from vfxmodal.values import ForceSource

    phi = np.array([[0.3 + 0.1j, 0.9 - 0.2j]])

    def source(strength, followed):
        point, direction = Curve.constant([1.0, 1.0]), Curve.constant([0.0, 1.0])
        return ForceSource("force", point, direction, Curve.constant(strength), per_playback_second=followed)

    args = (np.array([2.0]), np.array([0.05]), lambda p: phi)
    a = run(*args, [source(10.0, True)], list(range(100)), 0.5 / 24, time_scale=0.5)
    b = run(*args, [source(20.0, False)], list(range(100)), 0.5 / 24, time_scale=0.5)
    np.testing.assert_allclose(a.state, b.state, rtol=1e-12)
    assert np.abs(a.state).max() > 0
