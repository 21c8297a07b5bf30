"""Tests of ``primer_env.core.trajectory``: the action <-> trajectory map shared by env and planners.

Expected values come from the FlatState the trajectory starts at, from hand-computed rotations of
frame f, from the Cox-de Boor basis of :mod:`primer_env.core.bspline`, and from the action layout
written down in docs/design.md#the-trajectory.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from primer_env.core.bspline import basis, clamped_uniform_knots
from primer_env.core.plan_store import PlanStore, sample_rows
from primer_env.core.trajectory import (
    ACTION_DIM,
    T_MAX,
    T_MIN,
    FlatState,
    Plan,
    Trajectory,
    action_from_duration,
    duration_from_action,
    validate_action,
    validate_actions,
)

SETTINGS = settings(max_examples=40, deadline=None)


def _vec(lo, hi):
    return arrays(np.float64, (3,), elements=st.floats(lo, hi, width=64))


@st.composite
def flat_states(draw):
    return FlatState(
        p=draw(_vec(-20.0, 20.0)),
        v=draw(_vec(-3.0, 3.0)),
        a=draw(_vec(-8.0, 8.0)),
        yaw=draw(st.floats(-10.0, 10.0)),
        yaw_rate=draw(st.floats(-3.0, 3.0)),
    )


actions = arrays(np.float64, (ACTION_DIM,), elements=st.floats(-1.0, 1.0, width=64))
start_times = st.floats(0.0, 100.0)


def _random_traj(rng, t0=0.0, state=None):
    if state is None:
        state = FlatState(
            rng.uniform(-5, 5, 3),
            rng.uniform(-2, 2, 3),
            rng.uniform(-3, 3, 3),
            float(rng.uniform(-3, 3)),
            float(rng.uniform(-1, 1)),
        )
    action = rng.uniform(-0.3, 0.3, ACTION_DIM)
    action[21] = rng.uniform(-0.5, 1.0)
    return Trajectory.from_action(action, state, t0)


# --- start and end ---------------------------------------------------------------------------------


@SETTINGS
@given(state=flat_states(), action=actions, t0=start_times)
def test_from_action_starts_at_state(state, action, t0):
    s = Trajectory.from_action(action, state, t0).sample([t0])
    np.testing.assert_allclose(s.p[0], state.p, atol=1e-9)
    np.testing.assert_allclose(s.v[0], state.v, atol=1e-9)
    np.testing.assert_allclose(s.a[0], state.a, atol=1e-8)
    assert s.yaw[0] == pytest.approx(state.yaw, abs=1e-9)
    assert s.yaw_rate[0] == pytest.approx(state.yaw_rate, abs=1e-9)


@SETTINGS
@given(state=flat_states(), action=actions, t0=start_times)
def test_from_action_ends_at_rest_and_hovers(state, action, t0):
    traj = Trajectory.from_action(action, state, t0)
    # Hand-computed end point: q7 = p + R(yaw) @ (25 * action[12:15]), yaw y7 = yaw + 10 pi a[20].
    c, s = math.cos(state.yaw), math.sin(state.yaw)
    fx, fy, fz = 25.0 * action[12:15]
    end_p = state.p + np.array([c * fx - s * fy, s * fx + c * fy, fz])
    end_yaw = state.yaw + 10.0 * math.pi * action[20]

    np.testing.assert_allclose(traj.pos_ctrl[7:], np.tile(end_p, (3, 1)), atol=1e-9)
    assert traj.yaw_ctrl[7] == traj.yaw_ctrl[8]

    times = traj.t_end + np.array([0.0, 0.1, 3.0, 50.0])
    out = traj.sample(times)
    np.testing.assert_allclose(out.p, np.tile(end_p, (4, 1)), atol=1e-8)
    np.testing.assert_allclose(out.yaw, end_yaw, atol=1e-8)
    # After the end (hover) every derivative is exactly zero; at t_end itself, t_end - t0 may round
    # just below the duration, so only the genuine rest at the end (v = a = yaw rate = 0) applies.
    for arr in (out.v[1:], out.a[1:], out.j[1:], out.yaw_rate[1:]):
        np.testing.assert_array_equal(arr, 0.0)
    scale = 1.0 + np.abs(traj.pos_ctrl).max()
    for arr, order in ((out.v[0], 1), (out.a[0], 2), (out.yaw_rate[0], 1)):
        np.testing.assert_allclose(arr, 0.0, atol=1e-6 * scale / T_MIN**order)
    # Genuine rest, not only the hover mask: the left limits at T of v, a and yaw rate vanish.
    np.testing.assert_allclose(traj.pos(traj.duration, nu=1), 0.0, atol=1e-9 * scale / T_MIN)
    np.testing.assert_allclose(traj.pos(traj.duration, nu=2), 0.0, atol=1e-8 * scale / T_MIN**2)
    assert abs(traj.yaw(traj.duration, nu=1)[0]) < 1e-8 * (1 + np.abs(traj.yaw_ctrl).max())


@SETTINGS
@given(state=flat_states(), action=actions)
def test_to_action_inverts_from_action(state, action):
    traj = Trajectory.from_action(action, state, 3.0)
    np.testing.assert_allclose(traj.to_action(state), action, atol=1e-12)


@given(state=flat_states(), action=actions, t0=start_times, seed=st.integers(0, 2**16))
@settings(max_examples=25, deadline=None)
def test_sample_matches_cox_de_boor(state, action, t0, seed):
    traj = Trajectory.from_action(action, state, t0)
    tau = np.random.default_rng(seed).uniform(0.0, traj.duration, 30)
    out = traj.sample(t0 + tau)
    pos_basis = basis(3, clamped_uniform_knots(3, 7, traj.duration), tau)
    yaw_basis = basis(2, clamped_uniform_knots(2, 7, traj.duration), tau)
    scale = 1.0 + np.abs(traj.pos_ctrl).max()
    np.testing.assert_allclose(out.p, pos_basis @ traj.pos_ctrl, atol=1e-9 * scale)
    np.testing.assert_allclose(out.yaw, yaw_basis @ traj.yaw_ctrl, atol=1e-9 * scale)


def test_hover_is_constant():
    traj = Trajectory.hover([1.0, 2.0, 3.0], 0.7, t0=2.0)
    out = traj.sample([0.0, 2.0, 5.0, 100.0])
    np.testing.assert_allclose(out.p, np.tile([1.0, 2.0, 3.0], (4, 1)), atol=1e-12)
    np.testing.assert_allclose(out.yaw, 0.7, atol=1e-12)
    np.testing.assert_allclose(out.v, 0.0, atol=1e-12)
    np.testing.assert_allclose(out.yaw_rate, 0.0, atol=1e-12)


def test_state_at_returns_flat_state():
    state = FlatState(np.array([1.0, 0, 2]), np.array([0.5, -0.2, 0]), np.zeros(3), 0.4, 0.3)
    traj = Trajectory.from_action(np.full(ACTION_DIM, 0.1), state, 5.0)
    back = traj.state_at(5.0)
    np.testing.assert_allclose(back.p, state.p, atol=1e-10)
    np.testing.assert_allclose(back.v, state.v, atol=1e-10)
    assert back.yaw == pytest.approx(0.4) and back.yaw_rate == pytest.approx(0.3)


# --- action encoding ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("bad", "match"),
    [
        (np.zeros(21), r"shape \(22,\)"),
        (np.zeros((2, 11)), r"shape \(22,\)"),
        (np.zeros((1, 22)), r"shape \(22,\)"),
        (np.r_[np.zeros(21), np.nan], "finite"),
        (np.r_[np.inf, np.zeros(21)], "finite"),
        (np.r_[np.zeros(21), 1.01], r"\[-1, 1\]"),
        (np.r_[-1.5, np.zeros(21)], r"\[-1, 1\]"),
    ],
    ids=["short", "2d", "row", "nan", "inf", "above", "below"],
)
def test_validate_action_rejects(bad, match):
    with pytest.raises(ValueError, match=match):
        validate_action(bad)
    with pytest.raises(ValueError, match=match):
        Trajectory.from_action(bad, FlatState.at_rest(np.zeros(3)), 0.0)
    # Stacked with valid ones, the bad entry is the one named, by its label.
    with pytest.raises(ValueError, match=r"actions\['drone_2'\] .*" + match):
        validate_actions([np.zeros(ACTION_DIM), bad], "actions", ["drone_1", "drone_2"])


def test_validate_actions_stacks_valid_entries():
    rows = [np.full(ACTION_DIM, 0.5), np.r_[np.ones(11), -np.ones(11)].tolist()]
    np.testing.assert_array_equal(validate_actions(rows), np.array(rows))
    assert validate_actions([]).shape == (0, ACTION_DIM)


def test_validate_action_names_the_argument_and_accepts_bounds():
    with pytest.raises(ValueError, match="drone_3 action"):
        validate_action(np.zeros(5), name="drone_3 action")
    edge = np.r_[np.ones(11), -np.ones(11)]
    np.testing.assert_array_equal(validate_action(edge), edge)
    validate_action(np.full(ACTION_DIM, 1.0 + 1e-9))  # within the rounding tolerance


@pytest.mark.parametrize(("a", "duration"), [(-1.0, 0.3), (0.0, 3.15), (0.5, 4.575), (1.0, 6.0)])
def test_duration_mapping(a, duration):
    assert (T_MIN, T_MAX) == (0.3, 6.0)
    assert duration_from_action(a) == pytest.approx(duration)
    assert action_from_duration(duration) == pytest.approx(a)
    action = np.zeros(ACTION_DIM)
    action[21] = a
    traj = Trajectory.from_action(action, FlatState.at_rest(np.zeros(3)), 0.0)
    assert traj.duration == pytest.approx(duration)
    assert traj.t_end == pytest.approx(duration)


_R = math.sqrt(0.5)


@pytest.mark.parametrize(
    ("yaw", "ahead", "left"),
    [
        (0.0, (1, 0, 0), (0, 1, 0)),
        (math.pi / 2, (0, 1, 0), (-1, 0, 0)),
        (math.pi, (-1, 0, 0), (0, -1, 0)),
        (-math.pi / 2, (0, -1, 0), (1, 0, 0)),
        (math.pi / 4, (_R, _R, 0), (-_R, _R, 0)),
    ],
)
def test_free_points_are_in_frame_f(yaw, ahead, left):
    p0 = np.array([1.0, -2.0, 3.0])
    state = FlatState(p0, np.zeros(3), np.zeros(3), yaw, 0.0)
    dist = np.array([1.0, 2.0, 3.0, 4.0, 5.0])  # metres along +x of frame f for q3..q7
    action = np.zeros(ACTION_DIM)
    action[0:15:3] = dist / 25.0
    action[13] = 0.2  # q7 also 5 m along +y of frame f
    action[14] = 0.1  # and 2.5 m up (z is not rotated)
    traj = Trajectory.from_action(action, state, 0.0)

    expected = p0 + dist[:, None] * np.array(ahead, float)
    expected[4] += 5.0 * np.array(left, float) + [0.0, 0.0, 2.5]
    np.testing.assert_allclose(traj.pos_ctrl[3:8], expected, atol=1e-12)
    np.testing.assert_allclose(traj.sample([traj.t_end]).p[0], expected[4], atol=1e-9)


def test_yaw_points_are_relative_to_current_yaw():
    state = FlatState.at_rest(np.zeros(3), yaw=1.0)
    action = np.zeros(ACTION_DIM)
    action[15:21] = [0.0, 0.01, 0.02, 0.03, 0.04, 0.05]
    traj = Trajectory.from_action(action, state, 0.0)
    expected = 1.0 + np.array([0.0, 0.01, 0.02, 0.03, 0.04, 0.05]) * 10.0 * math.pi
    np.testing.assert_allclose(traj.yaw_ctrl[2:8], expected, atol=1e-12)
    assert traj.yaw_ctrl[8] == pytest.approx(expected[-1])
    assert traj.sample([traj.t_end]).yaw[0] == pytest.approx(1.0 + 0.5 * math.pi)


# --- plans ----------------------------------------------------------------------------------------


def _assert_same_samples(got, want):
    for field in ("p", "v", "a", "j", "yaw", "yaw_rate", "yaw_acc"):
        np.testing.assert_allclose(getattr(got, field), getattr(want, field), atol=1e-10)


def test_plan_then_flies_old_before_switch_and_new_after():
    rng = np.random.default_rng(0)
    old = _random_traj(rng, t0=0.0)
    t_switch = 0.37 * old.duration
    new = _random_traj(rng, t0=t_switch, state=old.state_at(t_switch))
    plan = Plan.single(old).then(new, t_switch, keep_after=0.0)
    assert plan.pieces == (old, new)
    assert plan.last is new

    before = np.linspace(0.0, t_switch - 1e-6, 20)
    after = np.linspace(t_switch, new.t_end + 2.0, 20)
    _assert_same_samples(plan.sample(before), old.sample(before))
    _assert_same_samples(plan.sample(after), new.sample(after))
    # The new piece starts from the old one's state, so the plan is continuous at the switch.
    left, right = plan.sample([t_switch - 1e-9]), plan.sample([t_switch])
    np.testing.assert_allclose(left.p, right.p, atol=1e-6)
    np.testing.assert_allclose(left.v, right.v, atol=1e-5)


def test_plan_then_drops_pieces_ending_before_keep_after_and_those_after_the_switch():
    rng = np.random.default_rng(1)
    a = _random_traj(rng, t0=0.0)
    b = _random_traj(rng, t0=1.0, state=a.state_at(1.0))
    c = _random_traj(rng, t0=2.0, state=b.state_at(2.0))
    plan = Plan.single(a).then(b, 1.0, keep_after=0.0)

    kept = plan.then(c, 2.0, keep_after=1.5)  # a is flown only until 1.0 < 1.5
    assert kept.pieces == (b, c)
    assert kept.switch_times == (1.0, 2.0)

    earlier = plan.then(c, 0.5, keep_after=0.0)  # b would start after the switch
    assert earlier.pieces == (a, c)
    assert earlier.switch_times == (0.0, 0.5)

    windows = plan.piece_windows()
    assert [(w[1], w[2]) for w in windows] == [(0.0, 1.0), (1.0, np.inf)]


def test_multi_piece_plan_accepts_empty_times():
    rng = np.random.default_rng(3)
    a = _random_traj(rng, t0=0.0)
    plan = Plan.single(a).then(_random_traj(rng, t0=1.0, state=a.state_at(1.0)), 1.0, 0.0)
    assert Plan.single(a).sample([]).p.shape == (0, 3)
    assert plan.sample([]).p.shape == (0, 3)


def test_stored_rows_sample_as_per_plan_raw_samples():
    rng = np.random.default_rng(2)
    plans = []
    for n_pieces in (1, 2, 3, 1):
        traj = _random_traj(rng, t0=rng.uniform(0, 1))
        plan = Plan.single(traj)
        t = traj.t0
        for _ in range(n_pieces - 1):
            t += rng.uniform(0.2, 1.0)
            plan = plan.then(_random_traj(rng, t0=t, state=plan.state_at(t)), t, keep_after=0.0)
        plans.append(plan)
    times = rng.uniform(-1.0, 10.0, (len(plans), 64))
    times[:, :3] = [0.0, 1.0, 5.0]
    store = PlanStore()
    rows = np.array([store.add(p) for p in plans])
    batch = sample_rows(store.table, store.timing, store.pieces, store.starts, store.count, rows, times, 4)
    assert batch.shape == (4, len(plans), 64, 4)
    for i, plan in enumerate(plans):
        np.testing.assert_allclose(batch[:, i], plan.raw_samples(times[i]), atol=1e-10)
        # Each time sampled from the piece flown then (selected here by hand).
        for k, t in enumerate(times[i]):
            starts = np.asarray(plan.switch_times)
            piece = plan.pieces[max(int(np.sum(starts <= t)) - 1, 0)]
            np.testing.assert_allclose(batch[:, i, k], piece.raw_samples(np.array([t]))[:, 0])
