"""Robust MADER deconfliction: safe with delays and localization error, and not vacuously so."""

from __future__ import annotations

import numpy as np
import pytest

from primer_env.core.comm import MessageBus
from primer_env.core.deconfliction import Deconfliction, PlanStatus
from primer_env.core.trajectory import FlatState, Plan, Trajectory
from primer_env.safety import safety_trial

EPISODES = 200


@pytest.mark.slow
def test_no_drone_collisions_with_deconfliction() -> None:
    results = [safety_trial(seed, deconfliction=True) for seed in range(EPISODES)]
    assert sum(r.collisions for r in results) == 0
    # Not vacuous: most plans were committed, so the drones really flew crossing paths.
    assert sum(r.committed for r in results) > 0.5 * sum(r.submitted for r in results)


@pytest.mark.slow
def test_collisions_occur_without_deconfliction() -> None:
    results = [safety_trial(seed, deconfliction=False) for seed in range(EPISODES)]
    assert sum(r.collisions > 0 for r in results) >= 5


def _pair(delta_max: float = 0.05) -> Deconfliction:
    decon = Deconfliction(2, 0.3, MessageBus(2, delta_max, np.random.default_rng(0)))
    decon.start([Plan.single(Trajectory.hover([2.0 * i, 0, 1], 0.0)) for i in range(2)], 0.0)
    return decon


def _move_to(start: np.ndarray, goal: np.ndarray, t0: float) -> Trajectory:
    action = np.zeros(22)
    action[:15] = np.tile((goal - start) / 25.0, 5)
    action[21] = -0.5
    return Trajectory.from_action(action, FlatState.at_rest(start), t0)


def _run(decon: Deconfliction, times: np.ndarray) -> list[int]:
    """Each drone's status after every time of ``times`` (one call per time, as a step would)."""
    status = np.zeros(decon.n, np.int64)
    seen = []
    for t in times:
        decon.run(np.array([t]), last_status=status)
        seen.append(status.copy())
    return seen


def test_the_start_plans_are_known_to_everyone() -> None:
    decon = _pair()
    held = decon.held_plans(0)
    assert list(held) == [1] and held[1] == (decon.committed(1), None)
    assert decon.held_plans(1)[0] == (decon.committed(0), None)


def test_conflicting_candidates_revert_and_clear_later() -> None:
    decon = _pair()
    middle = np.array([1.0, 0.0, 1.0])
    decon.submit(0, _move_to(np.array([0.0, 0, 1]), middle, 0.5), 0.5, 0.1, 0.0)
    decon.submit(1, _move_to(np.array([2.0, 0, 1]), middle, 0.5), 0.5, 0.1, 0.0)
    seen = np.array(_run(decon, np.arange(0.01, 0.5, 0.01)))
    # Both published before seeing the other: at least one detects the conflict and reverts.
    assert (seen == PlanStatus.CONFLICT).any()
    assert not ((seen[:, 0] == PlanStatus.COMMITTED).any() and (seen[:, 1] == PlanStatus.COMMITTED).any())
    _run(decon, np.array([1.0]))  # every message delivered
    # Every cycle ended with a committed-only broadcast (commit, or revert re-announcing the
    # committed plan), so no stale candidate remains stored anywhere.
    for i in range(2):
        assert all(cand is None for _, cand in decon.held_plans(i).values())
    assert decon.check_seconds.sum() > 0 and decon.submitted.tolist() == [1, 1]


def test_plan_available_after_a_is_late() -> None:
    decon = _pair()
    decon.submit(0, _move_to(np.array([0.0, 0, 1]), np.array([0.0, 1.0, 1.0]), 0.2), 0.2, 0.3, 0.0)
    seen = _run(decon, np.arange(0.01, 0.4, 0.01))
    assert seen[-1][0] == PlanStatus.LATE
    assert decon.committed(0).last.duration == pytest.approx(6.0)  # still the start hover


def test_a_clear_plan_commits_after_the_delay_check() -> None:
    decon = _pair()
    traj = _move_to(np.array([0.0, 0, 1]), np.array([0.0, -1.0, 1.0]), 0.5)  # away from drone 1
    decon.submit(0, traj, 0.5, 0.1, 0.0)
    seen = [s[0] for s in _run(decon, np.arange(0.01, 0.3, 0.01))]
    first = seen.index(PlanStatus.COMMITTED)
    assert 0.1 + 0.05 - 1e-9 <= 0.01 * (first + 1) <= 0.1 + 0.05 + 0.01 + 1e-9  # available + delta_max
    assert decon.committed(0).last is traj
    assert decon.held_plans(1)[0][0] is decon.committed(0)  # drone 1 was told


def test_busy_drone_rejects_a_second_plan() -> None:
    decon = _pair()
    traj = _move_to(np.array([0.0, 0, 1]), np.array([0.0, 1.0, 1.0]), 0.5)
    decon.submit(0, traj, 0.5, 0.1, 0.0)
    with pytest.raises(RuntimeError, match="already has a plan"):
        decon.submit(0, traj, 0.5, 0.1, 0.0)
