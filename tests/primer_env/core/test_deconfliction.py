"""Robust MADER deconfliction: safe with delays and localization error, and not vacuously so."""

from __future__ import annotations

import numpy as np
import pytest

from primer_env.core.comm import MessageBus
from primer_env.core.deconfliction import Deconflictor, PlanStatus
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


def _pair(delta_max: float = 0.05):
    bus = MessageBus(2, delta_max, np.random.default_rng(0))
    drones = [Deconflictor(i, 0.3, delta_max) for i in range(2)]
    for i, d in enumerate(drones):
        d.start(Plan.single(Trajectory.hover([2.0 * i, 0, 1], 0.0)), 0.0, bus)
    for receiver, msg in bus.pop_due(np.inf):
        drones[receiver].receive(msg, 0.0, bus)
    return bus, drones


def _move_to(start: np.ndarray, goal: np.ndarray, t0: float) -> Trajectory:
    action = np.zeros(22)
    action[:15] = np.tile((goal - start) / 25.0, 5)
    action[21] = -0.5
    return Trajectory.from_action(action, FlatState.at_rest(start), t0)


def test_conflicting_candidates_revert_and_clear_later() -> None:
    bus, (d0, d1) = _pair()
    middle = np.array([1.0, 0.0, 1.0])
    d0.submit(_move_to(np.array([0.0, 0, 1]), middle, 0.5), 0.5, 0.1, 0.0)
    d1.submit(_move_to(np.array([2.0, 0, 1]), middle, 0.5), 0.5, 0.1, 0.0)
    statuses = {0: [], 1: []}
    for t in np.arange(0.01, 0.5, 0.01):
        for i, d in enumerate((d0, d1)):
            for receiver, msg in bus.pop_due(t):
                s = (d0, d1)[receiver].receive(msg, t, bus)
                if s is not None:
                    statuses[receiver].append(s)
            s = d.advance(t, bus)
            if s is not None:
                statuses[i].append(s)
    # Both published before seeing the other: at least one detects the conflict and reverts.
    assert PlanStatus.CONFLICT in statuses[0] + statuses[1]
    assert not (PlanStatus.COMMITTED in statuses[0] and PlanStatus.COMMITTED in statuses[1])
    for receiver, msg in bus.pop_due(np.inf):
        (d0, d1)[receiver].receive(msg, 1.0, bus)
    # Every cycle ended with a committed-only broadcast (commit, or revert re-announcing the
    # committed plan), so no stale candidate remains stored anywhere.
    for d in (d0, d1):
        assert all(msg.candidate is None for _, msg in d.received.values())


def test_plan_available_after_a_is_late() -> None:
    bus, (d0, _) = _pair()
    d0.submit(_move_to(np.array([0.0, 0, 1]), np.array([0.0, 1.0, 1.0]), 0.2), 0.2, 0.3, 0.0)
    status = None
    for t in np.arange(0.01, 0.4, 0.01):
        status = d0.advance(t, bus) or status
    assert status == PlanStatus.LATE
    assert d0.committed.last.duration == pytest.approx(6.0)  # still the start hover


def test_busy_drone_rejects_a_second_plan() -> None:
    _, (d0, _) = _pair()
    traj = _move_to(np.array([0.0, 0, 1]), np.array([0.0, 1.0, 1.0]), 0.5)
    d0.submit(traj, 0.5, 0.1, 0.0)
    with pytest.raises(RuntimeError, match="already has a plan"):
        d0.submit(traj, 0.5, 0.1, 0.0)
