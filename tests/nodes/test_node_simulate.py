"""simulate: one damped oscillator per mode; rings at the mode's frequency with its damping."""

import numpy as np
import pytest
import scipy.optimize

from vfxmodal.errors import ParameterError
from vfxmodal.io.modefile import Mode, ModeSet
from vfxmodal.testing import NodeHarness
from vfxmodal.values import ForceSource, Trajectory


def _modes():
    shape = np.zeros((20, 30, 2), np.complex64)
    shape[:, :, 1] = 1.0
    return ModeSet([Mode(3.0, 0.02, shape), Mode(7.0, 0.01, shape * 0.3)], fps=60)


def _kick():
    one = lambda f: np.asarray(1.0)  # noqa: E731
    return ForceSource("impulse", lambda f: np.array([10.0, 10.0]), lambda f: np.array([0.0, 1.0]), one, [1001])


def test_an_impulse_rings_at_the_mode_frequency_with_its_damping():
    h = NodeHarness("simulate", inputs={"modes": _modes(), "forces": [_kick()]}, frames=(1001, 1300), fps=60)
    state = h.evaluate()
    assert isinstance(state, Trajectory)
    q = np.array([state.q(f)[0].real for f in range(1002, 1300)])
    t = np.arange(len(q)) / 60

    def model(t, a, f, xi, ph):
        return a * np.exp(-xi * 2 * np.pi * f * t) * np.cos(2 * np.pi * f * t + ph)

    (_, f, xi, _), _ = scipy.optimize.curve_fit(model, t, q, p0=[q.max(), 3.0, 0.02, 0.0])
    assert abs(f - 3.0) / 3.0 < 1e-3 and abs(xi - 0.02) < 2e-4  # exact integration: measured 0.0 %, 0.02


def test_damping_and_mass_are_checked_against_the_modes():
    inputs = {"modes": _modes(), "forces": [_kick()]}
    assert NodeHarness("simulate", inputs=inputs, params={"damping": [0.1, 0.2, 0.3]}).problems() == [
        "node.damping: expected one value or 2 (one per mode of the mode file), got 3"
    ]
    with pytest.raises(ParameterError, match="damping: expected >= 0, got -0.1"):
        NodeHarness("simulate", inputs=inputs, params={"damping": -0.1})
    with pytest.raises(ParameterError, match="time_scale: expected > 0, got 0"):
        NodeHarness("simulate", inputs=inputs, params={"time_scale": 0})
    with pytest.raises(ParameterError, match="mass: expected > 0"):
        NodeHarness("simulate", inputs=inputs, params={"mass": [1, 0]})
