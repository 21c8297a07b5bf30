"""The plan store: rows sample as their plans do, build a drone's candidate as Plan.then does, and
survive compaction unchanged."""

from __future__ import annotations

import numpy as np
import pytest

from primer_env.core.collision import plan_boxes, trajectory_boxes
from primer_env.core.plan_store import MAX_PIECES, PlanStore, sample_rows, submit_rows
from primer_env.core.trajectory import (
    START_POS,
    START_YAW,
    FlatState,
    Plan,
    Trajectory,
    table_matrix,
)


def _traj(rng: np.random.Generator, t0: float) -> Trajectory:
    state = FlatState(
        rng.uniform(-1, 1, 3), rng.uniform(-1, 1, 3), rng.uniform(-2, 2, 3), rng.uniform(-3, 3), 0.3
    )
    return Trajectory.from_action(rng.uniform(-0.2, 0.2, 22), state, t0)


def _plan(rng: np.random.Generator) -> Plan:
    plan = Plan.single(_traj(rng, 0.0))
    for t_switch in (0.4, 1.1):
        plan = plan.then(_traj(rng, t_switch), t_switch, 0.0)
    return plan


def _samples(store: PlanStore, rows: list[int], t: np.ndarray) -> np.ndarray:
    times = np.broadcast_to(t, (len(rows), len(t))).copy()
    args = store.table, store.timing, store.pieces, store.starts, store.count
    return sample_rows(*args, np.array(rows), times, 4)


def _boxes(store: PlanStore, row: int) -> np.ndarray:
    first, count = store.span[row]
    return np.concatenate([store.box_t[first : first + count], store.box[first : first + count]], axis=1)


def test_rows_sample_and_box_as_their_plans() -> None:
    rng = np.random.default_rng(0)
    plans = [_plan(rng) for _ in range(3)]
    store = PlanStore()
    rows = [store.add(p) for p in plans]
    t = np.linspace(-0.5, 9.0, 97)
    got = _samples(store, rows, t)
    for i, plan in enumerate(plans):
        np.testing.assert_allclose(got[:, i], plan.raw_samples(t), rtol=0, atol=1e-12)
        ref = plan_boxes(plan)
        np.testing.assert_array_equal(
            _boxes(store, rows[i]), np.column_stack([ref.t_lo, ref.t_hi, ref.lo, ref.hi])
        )
    assert store.plan(rows[0]) is plans[0]  # the object it was made from


def test_a_candidate_is_the_committed_plan_then_the_new_trajectory() -> None:
    rng = np.random.default_rng(1)
    store = PlanStore()
    committed = _plan(rng)
    row = store.add(committed)
    action, t_a, t_decision = rng.uniform(-0.2, 0.2, 22), 1.5, 1.3
    state = committed.raw_samples(np.array([t_a]))[:, 0]  # (4, 4) at A
    store.reserve(1, 2)
    cand, check = submit_rows(
        action, state, t_a, t_decision, row, store.bezier, table_matrix(), START_POS, START_YAW,
        store.table, store.ctrl, store.yaw, store.timing, store.pieces, store.starts, store.count,
        store.used, store.bounds, store.span, store.box_t, store.box,
    )  # fmt: skip
    s = state
    traj = Trajectory.from_action(action, FlatState(s[0, :3], s[1, :3], s[2, :3], s[0, 3], s[1, 3]), t_a)
    expected = committed.then(traj, t_a, t_decision)
    made = store.plan(cand)
    assert made.switch_times == expected.switch_times
    t = np.linspace(0.0, 9.0, 91)
    np.testing.assert_allclose(made.raw_samples(t), expected.raw_samples(t), rtol=0, atol=1e-12)
    ref = trajectory_boxes(traj)
    np.testing.assert_allclose(
        _boxes(store, check), np.column_stack([ref.t_lo, ref.t_hi, ref.lo, ref.hi]), atol=1e-12
    )


def test_compaction_keeps_the_live_rows_unchanged() -> None:
    rng = np.random.default_rng(2)
    store = PlanStore()
    rows = [store.add(_plan(rng)) for _ in range(12)]
    t = np.linspace(0.0, 8.0, 41)
    live = np.array([rows[3], rows[7], rows[11], -1])
    before = _samples(store, [rows[3], rows[7], rows[11]], t)
    boxes = [_boxes(store, r) for r in live[:3]]
    row_map = store.compact(live)
    assert row_map.tolist() == [-1, -1, -1, 0, -1, -1, -1, 1, -1, -1, -1, 2]
    assert store.used.tolist()[1] == 3
    np.testing.assert_array_equal(_samples(store, [0, 1, 2], t), before)
    for new, ref in enumerate(boxes):
        np.testing.assert_array_equal(_boxes(store, new), ref)


def test_a_plan_of_too_many_pieces_is_refused() -> None:
    rng = np.random.default_rng(3)
    plan = Plan.single(_traj(rng, 0.0))
    for k in range(MAX_PIECES):
        plan = plan.then(_traj(rng, 0.1 * (k + 1)), 0.1 * (k + 1), 0.0)
    with pytest.raises(ValueError, match="at most 8 pieces"):
        PlanStore().add(plan)


def test_a_rows_boxes_come_in_time_order() -> None:
    # collision.boxes_meet sweeps the boxes in time: both ends must never decrease along a row.
    rng = np.random.default_rng(4)
    store = PlanStore()
    for _ in range(20):
        row = store.add(_plan(rng))
        ends = _boxes(store, row)[:, :2]
        assert (np.diff(ends, axis=0) >= 0).all()
        assert (ends[:, 0] <= ends[:, 1]).all()


def test_a_candidate_of_too_many_pieces_still_flown_is_refused() -> None:
    rng = np.random.default_rng(5)
    plan = Plan.single(_traj(rng, 0.0))
    for k in range(MAX_PIECES - 1):  # MAX_PIECES pieces, all still flown after t = 0
        plan = plan.then(_traj(rng, 0.1 * (k + 1)), 0.1 * (k + 1), 0.0)
    store = PlanStore()
    row = store.add(plan)
    store.reserve(1, 2)
    state = plan.raw_samples(np.array([2.0]))[:, 0]
    with pytest.raises(ValueError, match="more than MAX_PIECES"):
        submit_rows(
            np.zeros(22), state, 2.0, 0.0, row, store.bezier, table_matrix(), START_POS, START_YAW,
            store.table, store.ctrl, store.yaw, store.timing, store.pieces, store.starts, store.count,
            store.used, store.bounds, store.span, store.box_t, store.box,
        )  # fmt: skip


def test_a_store_grows_past_its_first_room_and_refuses_none() -> None:
    rng = np.random.default_rng(6)
    with pytest.raises(ValueError, match="rows must be >= 1"):
        PlanStore(rows=0)
    store, plans = PlanStore(rows=1), [_plan(rng) for _ in range(5)]
    rows = [store.add(plan) for plan in plans]
    assert rows == list(range(5)) and len(store.count) >= 5
    for row, plan in zip(rows, plans, strict=True):
        assert store.count[row] == len(plan.pieces)
