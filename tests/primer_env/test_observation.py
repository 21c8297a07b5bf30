"""Tests of ``primer_env.observation``: slot encoding, the control-point fit, and ``own``.

Frame-f expectations are rotations worked out by hand; the fit is checked on trajectories that are
themselves cubic B-splines (evaluated with the Cox-de Boor basis), which it must reproduce.
"""

import math

import numpy as np
import pytest

from primer_env.core.bspline import basis, clamped_uniform_knots
from primer_env.observation import (
    FIT_TIMES,
    OWN_DIM,
    SLOT_DIM,
    decode_ctrl,
    encode_own,
    encode_slots,
    fit_ctrl,
    observation_space,
)

KNOTS = clamped_uniform_knots(3, 7, 6.0)


def _spline_samples(ctrl):
    """Samples at FIT_TIMES of the cubic 7-segment B-spline over 6 s with control points ctrl."""
    return basis(3, KNOTS, FIT_TIMES) @ ctrl


def _encode(samples, *args, **kwargs):
    """``encode_slots`` on world-frame centre samples ``(n, k, 20, 3)`` (fitted first)."""
    return encode_slots(fit_ctrl(samples), *args, **kwargs)


def _constant(points):
    """Samples ``(k, 20, 3)`` of obstacles that stay at ``points`` ``(k, 3)``."""
    return np.repeat(np.asarray(points, float)[:, None, :], len(FIT_TIMES), axis=1)


# --- encode_slots ---------------------------------------------------------------------------------


def test_slots_are_sorted_nearest_first_and_padded():
    points = np.array([[5.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 3.0]])
    sizes = np.array([[0.5, 0.5, 0.5], [1.0, 1.0, 1.0], [1.5, 0.3, 0.6]])
    slots, mask = _encode(
        _constant(points)[None],
        np.ones((1, 3), bool),
        sizes[None],
        np.zeros((1, 3)),
        np.zeros(1),
        max_slots=5,
        what="obstacles",
    )
    assert slots.shape == (1, 5, SLOT_DIM) and mask.shape == (1, 5)
    np.testing.assert_array_equal(mask[0], [1, 1, 1, 0, 0])
    np.testing.assert_array_equal(slots[0, 3:], 0.0)
    for slot, i in zip(slots[0, :3], [1, 2, 0], strict=True):  # distances 1, 3, 5
        ctrl, size = decode_ctrl(slot)
        np.testing.assert_allclose(ctrl, np.tile(points[i], (10, 1)), atol=1e-9)
        np.testing.assert_allclose(size, sizes[i], atol=1e-12)


def test_invalid_entries_are_skipped_even_when_nearest():
    points = np.array([[0.5, 0.0, 0.0], [4.0, 0.0, 0.0], [200.0, -300.0, 9.0], [2.0, 0.0, 0.0]])
    valid = np.array([[False, True, False, True]])
    slots, mask = _encode(
        _constant(points)[None],
        valid,
        np.ones((1, 4, 3)),
        np.zeros((1, 3)),
        np.zeros(1),
        max_slots=2,
        what="obstacles",
    )
    np.testing.assert_array_equal(mask, [[1, 1]])
    np.testing.assert_allclose(decode_ctrl(slots[0, 0])[0][0], [2.0, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(decode_ctrl(slots[0, 1])[0][0], [4.0, 0.0, 0.0], atol=1e-9)


def test_per_drone_frames_and_sorting():
    # Two drones at different places and yaws look at the same two obstacles.
    points = np.array([[1.0, 2.0, 1.0], [4.0, 2.0, 1.0]])
    samples = np.stack([_constant(points)] * 2)
    p = np.array([[1.0, 0.0, 1.0], [5.0, 2.0, 1.0]])
    yaw = np.array([math.pi / 2, math.pi])
    slots, mask = _encode(
        samples, np.ones((2, 2), bool), np.ones((2, 2, 3)), p, yaw, max_slots=3, what="obstacles"
    )
    np.testing.assert_array_equal(mask, [[1, 1, 0], [1, 1, 0]])
    first = [decode_ctrl(slots[d, 0])[0][0] for d in range(2)]
    # Drone 0 (yaw pi/2): obstacle 0 is 2 m along world +y = straight ahead in frame f.
    np.testing.assert_allclose(first[0], [2.0, 0.0, 0.0], atol=1e-9)
    # Drone 1 (yaw pi): obstacle 1 is 1 m along world -x = straight ahead in frame f.
    np.testing.assert_allclose(first[1], [1.0, 0.0, 0.0], atol=1e-9)
    # Drone 0's second slot: obstacle 1 at world offset (3, 2, 0) -> frame f (2, -3, 0).
    np.testing.assert_allclose(decode_ctrl(slots[0, 1])[0][0], [2.0, -3.0, 0.0], atol=1e-9)


def test_sorting_uses_the_distance_at_the_planning_time():
    ctrl = np.zeros((1, 2, 10, 3))
    ctrl[0, 0, :, 0] = np.linspace(1.0, 20.0, 10)  # starts 1 m away, then leaves
    ctrl[0, 1, :, 1] = 3.0  # stays 3 m away
    slots, _ = encode_slots(
        ctrl,
        np.ones((1, 2), bool),
        np.ones((1, 2, 3)),
        np.zeros((1, 3)),
        np.zeros(1),
        max_slots=2,
        what="obstacles",
    )
    np.testing.assert_allclose(decode_ctrl(slots[0, 0])[0][:, 0], np.linspace(1.0, 20.0, 10))
    np.testing.assert_allclose(decode_ctrl(slots[0, 1])[0][:, 1], 3.0)


@pytest.mark.parametrize("nudge", [-1e-12, 0.0, 1e-12])
def test_near_ties_sort_by_entry_index(nudge):
    # Round-off (about 1e-15 m here) must not reorder equidistant entries; 1 mm apart, it does.
    ctrl = np.zeros((1, 3, 10, 3))
    ctrl[0, 0, :, 1] = 5.0 + nudge  # 5 m on +y
    ctrl[0, 1, :, 0] = 5.0  # 5 m on +x
    ctrl[0, 2, :, 0] = -4.999  # 1 mm nearer: first whatever its index
    slots, _ = encode_slots(
        ctrl, np.ones((1, 3), bool), np.ones((1, 3, 3)), np.zeros((1, 3)), np.zeros(1), 3, "agents"
    )
    first = [decode_ctrl(slots[0, k])[0][0] for k in range(3)]
    np.testing.assert_allclose(first, [[-4.999, 0, 0], [0, 5.0 + nudge, 0], [5.0, 0, 0]], atol=1e-9)


def test_too_many_valid_entries_raise():
    with pytest.raises(ValueError, match="agents"):
        _encode(
            np.zeros((1, 3, 20, 3)),
            np.ones((1, 3), bool),
            np.ones((1, 3, 3)),
            np.zeros((1, 3)),
            np.zeros(1),
            max_slots=2,
            what="agents",
        )


def test_no_valid_entries_gives_empty_slots():
    slots, mask = _encode(
        np.ones((2, 3, 20, 3)),
        np.zeros((2, 3), bool),
        np.ones((2, 3, 3)),
        np.zeros((2, 3)),
        np.zeros(2),
        max_slots=4,
        what="obstacles",
    )
    np.testing.assert_array_equal(slots, np.zeros((2, 4, SLOT_DIM)))
    np.testing.assert_array_equal(mask, np.zeros((2, 4)))


def test_slots_are_clipped_to_unit_range():
    far = _constant([[60.0, 0.0, 0.0]])[None]  # 60 m > POS_SCALE = 25 m
    slots, _ = _encode(
        far,
        np.ones((1, 1), bool),
        np.full((1, 1, 3), 9.0),
        np.zeros((1, 3)),
        np.zeros(1),
        max_slots=1,
        what="obstacles",
    )
    assert slots.max() == 1.0 and slots.min() >= -1.0


# --- the control-point fit ------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(5))
def test_fit_reproduces_a_cubic_bspline(seed):
    rng = np.random.default_rng(seed)
    ctrl = rng.uniform(-20.0, 20.0, (10, 3))
    fitted = fit_ctrl(_spline_samples(ctrl)[None])
    assert fitted.shape == (1, 10, 3)
    np.testing.assert_allclose(fitted[0], ctrl, atol=1e-8)
    size = rng.uniform(0.1, 2.0, 3)
    slot = np.concatenate([ctrl.ravel() / 25.0, size / 3.0])
    back_ctrl, back_size = decode_ctrl(slot)
    np.testing.assert_allclose(back_ctrl, ctrl, atol=1e-12)
    np.testing.assert_allclose(back_size, size, atol=1e-12)


def test_encoded_slot_decodes_to_the_trajectory_in_frame_f():
    rng = np.random.default_rng(7)
    ctrl_f = rng.uniform(-15.0, 15.0, (10, 3))
    p, yaw = np.array([2.0, -1.0, 1.5]), 0.8
    c, s = math.cos(yaw), math.sin(yaw)
    to_world = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    world = _spline_samples(ctrl_f @ to_world.T + p)
    slots, _ = _encode(
        world[None, None],
        np.ones((1, 1), bool),
        np.full((1, 1, 3), 0.5),
        p[None],
        np.array([yaw]),
        max_slots=1,
        what="agents",
    )
    ctrl, size = decode_ctrl(slots[0, 0])
    np.testing.assert_allclose(ctrl, ctrl_f, atol=1e-8)
    np.testing.assert_allclose(size, [0.5] * 3, atol=1e-12)


# --- own ------------------------------------------------------------------------------------------


def _own(p, v, a, yaw, yaw_rate, goal, due):
    return encode_own(
        np.array([p], float),
        np.array([v], float),
        np.array([a], float),
        np.array([yaw], float),
        np.array([yaw_rate], float),
        np.array([goal], float),
        np.array([due]),
    )[0]


def test_own_in_frame_f_with_far_goal_clipped():
    # yaw = pi/2: world +x is frame-f -y, world +y is frame-f +x.
    own = _own(
        p=[1.0, 1.0, 1.0],
        v=[1.0, 0.0, 0.0],
        a=[0.0, 3.0, -1.5],
        yaw=math.pi / 2,
        yaw_rate=-2.0,
        goal=[31.0, 1.0, 1.0],
        due=True,
    )
    assert own.shape == (OWN_DIM,)
    np.testing.assert_allclose(own[0:3], [0.0, -0.1, 0.0], atol=1e-12)  # v / 10 m/s
    np.testing.assert_allclose(own[3:6], [0.1, 0.0, -0.05], atol=1e-12)  # a / 30 m/s^2
    assert own[6] == pytest.approx(-0.2)  # yaw rate / 10 rad/s
    np.testing.assert_allclose(own[7:10], [0.0, -1.0, 0.0], atol=1e-12)  # 30 m -> 10 m
    assert own[10] == 1.0


def test_own_near_goal_not_clipped_and_direction_kept():
    own = _own(
        p=[0.0, 0.0, 2.0], v=[0, 0, 0], a=[0, 0, 0], yaw=0.0, yaw_rate=0.0, goal=[3.0, 4.0, 2.0], due=False
    )
    np.testing.assert_allclose(own[7:10], [0.3, 0.4, 0.0], atol=1e-12)
    assert own[10] == 0.0
    far = _own(
        p=[0.0, 0.0, 0.0], v=[0, 0, 0], a=[0, 0, 0], yaw=0.0, yaw_rate=0.0, goal=[30.0, 0.0, 40.0], due=False
    )
    np.testing.assert_allclose(far[7:10], [0.6, 0.0, 0.8], atol=1e-12)  # 50 m scaled to 10 m


def test_own_is_clipped():
    own = _own(
        p=[0, 0, 0], v=[50.0, 0, 0], a=[0, 0, -100.0], yaw=0.0, yaw_rate=40.0, goal=[0, 0, 0], due=False
    )
    assert own[0] == 1.0 and own[5] == -1.0 and own[6] == 1.0


def test_observation_space_shapes():
    space = observation_space(max_obstacles=3, max_agents=2)
    assert space["own"].shape == (OWN_DIM,)
    assert space["obstacles"].shape == (3, SLOT_DIM)
    assert space["obstacles_mask"].shape == (3,)
    assert space["agents"].shape == (2, SLOT_DIM)
    assert space["agents_mask"].shape == (2,)
