"""force_track: force sources from parameters; meaningless ones are refused up front."""

import numpy as np
import pytest

from vfxmodal.errors import ParameterError
from vfxmodal.testing import NodeHarness
from vfxmodal.values import ForceSource


def test_an_impulse_at_a_point():
    params = {"kind": "impulse", "point": [10, 20], "direction": [0, 2], "strength": 3, "at": [1003, 1005]}
    (src,) = NodeHarness("force_track", params=params).evaluate()
    assert isinstance(src, ForceSource) and src.kind == "impulse" and src.at == [1003, 1005]
    assert np.allclose(src.point(1004), [10, 20]) and float(src.strength(1004)) == 3.0


def test_points_share_the_force():
    srcs = NodeHarness("force_track", params={"points": [[1, 2], [3, 4]], "strength": 1}).evaluate()
    assert [tuple(s.point(1001)) for s in srcs] == [(1, 2), (3, 4)]


def test_nonsense_is_refused():
    with pytest.raises(ParameterError, match="a direction must not be zero"):
        NodeHarness("force_track", params={"point": [1, 1], "direction": [0, 0]})
    with pytest.raises(ParameterError, match="the key at frame 1010: a direction must not be zero"):
        NodeHarness("force_track", params={"point": [1, 1], "direction": {"keys": [[1001, [1, 0]], [1010, [0, 0]]]}})
    assert NodeHarness("force_track", params={"kind": "impulse", "point": [1, 1]}).problems() == [
        "node.at: an impulse needs the frame it happens at"
    ]
    problems = NodeHarness(
        "force_track", params={"kind": "pull", "point": [1, 1], "at": 1005, "release": 1004}
    ).problems()
    assert problems == ["node.release: frame 1004 is not after the first 'at' frame 1005"]
    assert NodeHarness("force_track", params={"kind": "force"}).problems() == [
        "node.point: give point, points, or a track to follow (follow: position)"
    ]
