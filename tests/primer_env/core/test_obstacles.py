"""Tests of ``primer_env.core.obstacles``: trefoil-knot box obstacles (docs/environment.md#scenarios).

Positions are compared with the documented formula written out with ``math.sin``/``math.cos`` (and, for
two parameter sets, with values worked out by hand), velocities with finite differences.
"""

import math

import numpy as np
import pytest

from primer_env.core.obstacles import TrefoilObstacles

# (centre, scale, offset, slower) per obstacle, hand-chosen.
PARAMS = [
    ((0.0, 0.0, 0.0), (1.0, 1.0, 1.0), 0.0, 1.0),
    ((1.0, -2.0, 1.5), (2.0, 2.0, 2.0), 0.0, 3.0),
    ((0.3, 0.7, 2.0), (1.5, 1.2, 0.8), 0.9, 2.5),
    ((-4.0, 5.0, 1.0), (0.5, 2.5, 1.0), -2.0, 0.7),
]
TIMES = [0.0, 1.234, 3.0 * math.pi / 2.0, 7.7, 40.0]


def _make(params=PARAMS, size=None):
    n = len(params)
    return TrefoilObstacles(
        center=np.array([p[0] for p in params]),
        scale=np.array([p[1] for p in params]),
        offset=np.array([p[2] for p in params]),
        slower=np.array([p[3] for p in params]),
        size=np.full((n, 3), 0.5) if size is None else size,
    )


def _design_formula(center, scale, o, slower, t):
    tau = t / slower
    x = scale[0] / 6 * (math.sin(tau + o) + 2 * math.sin(2 * tau + o)) + center[0]
    y = scale[1] / 5 * (math.cos(tau + o) - 2 * math.cos(2 * tau + o)) + center[1]
    z = scale[2] / 2 * (-math.sin(3 * tau + o)) + center[2]
    return (x, y, z)


def test_position_against_design_formula():
    obs = _make()
    got = obs.position(TIMES)
    assert got.shape == (len(TIMES), len(PARAMS), 3)
    for k, t in enumerate(TIMES):
        for i, params in enumerate(PARAMS):
            np.testing.assert_allclose(got[k, i], _design_formula(*params, t), atol=1e-12)


def test_position_hand_values():
    obs = _make()
    # Obstacle 0 at t = 0: x = 0, y = (1 - 2) / 5, z = 0.
    np.testing.assert_allclose(obs.position(0.0)[0, 0], [0.0, -0.2, 0.0], atol=1e-12)
    # Obstacle 1 at t = 3 pi / 2 (tau = pi / 2): x = 1 + 1/3, y = -2 + 0.8, z = 1.5 + 1.
    np.testing.assert_allclose(obs.position(3.0 * math.pi / 2.0)[0, 1], [4.0 / 3.0, -1.2, 2.5], atol=1e-12)


def test_position_is_periodic():
    obs = _make()
    period = 2.0 * math.pi * obs.slower
    for i in range(obs.num):
        np.testing.assert_allclose(obs.position(1.3 + period[i])[0, i], obs.position(1.3)[0, i], atol=1e-9)


def test_velocity_matches_finite_differences():
    obs = _make()
    t = np.linspace(0.0, 30.0, 97)
    h = 1e-5
    fd = (obs.position(t + h) - obs.position(t - h)) / (2 * h)
    np.testing.assert_allclose(obs.velocity(t), fd, atol=1e-7)


def test_speed_bound_bounds_velocity_per_axis():
    obs = _make()
    t = np.linspace(0.0, 2.0 * math.pi * obs.slower.max(), 40001)
    peak = np.abs(obs.velocity(t)).max(axis=0)  # (n, 3)
    bound = obs.speed_bound()
    assert bound.shape == (obs.num, 3)
    assert np.all(peak <= bound + 1e-12)
    # The z bound (3/2 * sz / slower) is attained: |cos(3 tau + o)| reaches 1.
    np.testing.assert_allclose(peak[:, 2], bound[:, 2], rtol=1e-4)
    # With o = 0 the x bound (5/6 * sx / slower) is attained at tau = 0.
    np.testing.assert_allclose(peak[:2, 0], bound[:2, 0], rtol=1e-6)


def test_zero_scale_is_static():
    obs = _make([((1.0, 2.0, 3.0), (0.0, 0.0, 0.0), 0.4, 2.0)])
    np.testing.assert_allclose(obs.position([0.0, 5.0])[:, 0], [[1, 2, 3], [1, 2, 3]])
    np.testing.assert_array_equal(obs.velocity([0.0, 5.0]), 0.0)
    np.testing.assert_array_equal(obs.speed_bound(), 0.0)


def _kwargs(**override):
    base = dict(
        center=np.zeros((2, 3)),
        scale=np.ones((2, 3)),
        offset=np.zeros(2),
        slower=np.ones(2),
        size=np.full((2, 3), 0.5),
    )
    base.update(override)
    return base


@pytest.mark.parametrize(
    ("override", "match"),
    [
        ({"scale": np.ones((1, 3))}, "scale"),
        ({"scale": np.ones((2, 2))}, "scale"),
        ({"center": np.zeros((2, 2))}, "center"),
        ({"offset": np.zeros(3)}, "offset"),
        ({"slower": np.ones((2, 1))}, "slower"),
        ({"size": np.ones(2)}, "size"),
        ({"slower": np.array([1.0, 0.0])}, "slower"),
        ({"slower": np.array([-1.0, 1.0])}, "slower"),
        ({"size": np.array([[0.5, 0.5, 0.0], [1, 1, 1]])}, "size"),
        ({"center": np.array([[0.0, np.nan, 0.0], [0, 0, 0]])}, "center"),
        ({"offset": np.array([0.0, np.inf])}, "offset"),
    ],
)
def test_invalid_parameters_raise(override, match):
    with pytest.raises(ValueError, match=match):
        TrefoilObstacles(**_kwargs(**override))


def test_lists_are_accepted_and_stored_as_arrays():
    obs = TrefoilObstacles([[0, 0, 1]], [[1, 1, 1]], [0.0], [3.0], [[0.5, 0.5, 0.5]])
    assert obs.num == 1
    assert isinstance(obs.center, np.ndarray) and obs.center.dtype == float
