"""Tests of ``primer_env.simulation.Swarm`` on hand-made scenes: the clock, the planning cycle
(submit, latency, commit, failure), arrival, collisions and the localization error's bound."""

from __future__ import annotations

import numpy as np
import pytest

from primer_env.baseline import straight_to_goal
from primer_env.config import EnvConfig
from primer_env.core.deconfliction import PlanStatus
from primer_env.core.obstacles import TrefoilObstacles
from primer_env.scenarios import Scenario
from primer_env.simulation import Swarm


def _scene(starts, goals, obstacle_centers=(), obstacle_size=0.5) -> Scenario:
    """Drones at rest facing +x; obstacles that do not move (trefoils of zero scale)."""
    centers = np.array(obstacle_centers, float).reshape(-1, 3)
    m = len(centers)
    obstacles = TrefoilObstacles(
        center=centers, scale=np.zeros((m, 3)), offset=np.zeros(m), slower=np.full(m, 3.0),
        size=np.full((m, 3), obstacle_size),
    )  # fmt: skip
    starts = np.array(starts, float)
    return Scenario(starts, np.zeros(len(starts)), np.array(goals, float), obstacles)


def _swarm(scene: Scenario, **settings) -> Swarm:
    defaults = {"perception": "oracle", "loc_error_bound": 0.0, "backoff_steps": 0}
    return Swarm(EnvConfig(**{**defaults, **settings}), scene, np.random.default_rng(0))


def _fly_straight(swarm: Swarm, steps: int, speed: float = 1.0) -> list:
    """Every due drone flies straight to its goal; the step results."""
    results = []
    for _ in range(steps):
        obs = swarm.observe_all(4, 4)
        for i in np.flatnonzero(swarm.due):
            swarm.submit(i, straight_to_goal({k: v[i] for k, v in obs.items()}, speed), 0.05, None)
        results.append(swarm.advance())
    return results


def test_the_clock_advances_by_whole_decision_steps_and_a_hover_stays_put():
    scene = _scene([[0.0, 0.0, 1.0]], [[4.0, 0.0, 1.0]])
    swarm = _swarm(scene)
    for k in range(1, 31):
        result = swarm.advance()
        assert swarm.steps == k and swarm.t == pytest.approx(0.1 * k, abs=1e-12)
        assert not result.collision.any() and not result.arrived_now.any()
    np.testing.assert_allclose(swarm.true_pos, scene.starts, atol=1e-12)


def test_a_submitted_plan_commits_after_its_latency_and_the_drone_flies_it_to_the_goal():
    swarm = _swarm(_scene([[0.0, 0.0, 1.0]], [[3.0, 0.0, 1.0]]))
    assert swarm.due[0] and swarm.t_a[0] == pytest.approx(0.25)  # 2.5 x (0.05 s latency + delta_max)
    obs = swarm.observe_all(4, 4)
    assert swarm.submit(0, straight_to_goal({k: v[0] for k, v in obs.items()}), 0.1, 0.1)
    assert not swarm.submit(0, np.zeros(22), 0.05, None)  # a plan in flight: a second one is refused
    swarm.advance()  # to t = 0.1, when it becomes available
    assert swarm.last_status[0] in (int(PlanStatus.COMPUTING), int(PlanStatus.DELAY_CHECK))
    swarm.advance()  # to t = 0.2: checked, delay-checked until 0.15, committed before A (0.25)
    assert swarm.last_status[0] == int(PlanStatus.COMMITTED)
    results = _fly_straight(swarm, 120)
    arrived = [k for k, r in enumerate(results) if r.arrived_now[0]]
    assert len(arrived) == 1, "arrives exactly once"
    assert np.linalg.norm(swarm.true_pos[0] - swarm.goals[0]) <= swarm.cfg.goal_tolerance
    assert swarm.arrived[0] and not swarm.due[0]  # an arrived drone plans no more


def test_a_bad_action_among_several_is_named_by_its_drone_and_nothing_is_submitted():
    swarm = _swarm(_scene([[0.0, 0.0, 1.0], [0.0, 2.0, 1.0], [0.0, 4.0, 1.0]], [[3.0, 0.0, 1.0]] * 3))
    with pytest.raises(ValueError, match=r"actions\[2\] entries must lie in \[-1, 1\]"):
        swarm.submit_all([0, 2], [np.zeros(22), np.full(22, 2.0)], [0.05, 0.05], [None, None])
    assert swarm.due.all() and swarm.last_status.tolist() == [int(PlanStatus.NONE)] * 3


def test_a_plan_available_after_its_replanning_point_is_discarded_as_late():
    swarm = _swarm(_scene([[0.0, 0.0, 1.0]], [[3.0, 0.0, 1.0]]))
    obs = swarm.observe_all(4, 4)
    swarm.submit(0, straight_to_goal({k: v[0] for k, v in obs.items()}), 0.25, 0.25)  # + 0.05 > A
    for _ in range(4):
        swarm.advance()
    assert swarm.last_status[0] == int(PlanStatus.LATE)
    np.testing.assert_allclose(swarm.true_pos[0], [0.0, 0.0, 1.0], atol=1e-12)  # still hovering


def test_a_failed_attempt_keeps_the_plan_for_its_compute_time():
    swarm = _swarm(_scene([[0.0, 0.0, 1.0]], [[3.0, 0.0, 1.0]]))
    assert swarm.fail(0, 0.35)
    assert swarm.last_status[0] == int(PlanStatus.FAILED)
    due_again = None
    for k in range(1, 10):
        swarm.advance()
        if swarm.due[0]:
            due_again = k
            break
    assert due_again == 4  # ceil(0.35 / 0.1) steps
    assert swarm.metrics.compute_times == [0.35]


def test_a_drone_flying_into_a_box_collides_on_true_positions():
    swarm = _swarm(
        _scene([[0.0, 0.0, 1.0]], [[4.0, 0.0, 1.0]], [[2.0, 0.0, 1.0]]), terminate_on_collision=False
    )
    for _ in range(60):
        before = swarm.true_pos[0, 0]
        if _fly_straight(swarm, 1)[0].collision[0]:
            break
    else:
        pytest.fail("the straight path runs through the box, but no collision was seen")
    # The 0.5 m box spans x 1.75..2.25 and the drone's 0.2 m box reaches it from x = 1.65 on.
    assert before < 1.65 <= swarm.true_pos[0, 0]
    assert swarm.metrics.summary()["collisions_drone_obstacle"] > 0


def test_two_drones_side_by_side_do_not_collide_and_an_overlap_would():
    apart = _swarm(_scene([[0.0, 0.0, 1.0], [0.0, 1.0, 1.0]], [[3.0, 0.0, 1.0], [3.0, 1.0, 1.0]]))
    assert not any(r.collision.any() for r in _fly_straight(apart, 50))
    close = _swarm(
        _scene([[0.0, 0.0, 1.0], [0.0, 0.15, 1.0]], [[3.0, 0.0, 1.0], [3.0, 0.15, 1.0]]),
        terminate_on_collision=False,
    )
    assert close.advance().collision.all()  # 0.15 m apart, 0.2 m boxes: they start overlapping


def test_the_localization_error_stays_within_its_bound():
    swarm = _swarm(
        _scene([[0.0, 0.0, 1.0], [0.0, 2.0, 1.0]], [[0.0, 0.0, 1.0], [0.0, 2.0, 1.0]]),
        loc_error_bound=0.05, loc_error_sigma=0.2,
    )  # fmt: skip
    worst = 0.0
    for _ in range(200):
        swarm.advance()
        worst = max(worst, float(np.abs(swarm.loc_error).max()))
    assert 0.02 < worst <= 0.05 + 1e-12  # it moves, and is reflected at the bound
