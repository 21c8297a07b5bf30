"""Tests of ``experts.nlp.TrajectoryNLP`` on its own: the problem's shape, its parameters, and
solutions that meet the goal, the horizon and every constraint it was built with."""

from __future__ import annotations

import numpy as np
import pytest

from experts.config import ExpertConfig
from experts.nlp import NUM_FREE, PIECES, TrajectoryNLP
from primer_env.core.trajectory import T_MAX, T_MIN

GOAL = np.array([3.0, 1.0, 0.0])


def _params(nlp: TrajectoryNLP, slots: int = 0, **fixed) -> np.ndarray:
    """A drone at rest in frame f; ``slots`` resting 0.5 m boxes 1.5 m to the side of the path."""
    ctrl = np.tile([1.5, -1.5, 0.0], (slots, 10, 1))
    half, speed = np.full((slots, 3), 0.45), np.zeros((slots, 3))
    return nlp.pack_params(np.zeros(3), np.zeros(3), 0.0, GOAL, ctrl, half, speed, **fixed)


def _x0(nlp: TrajectoryNLP, total_time: float = 3.0) -> np.ndarray:
    free = np.linspace(0.2, 1.0, 5)[:, None] * GOAL  # q3..q7 along the straight line
    x0 = np.concatenate([free.ravel(), np.zeros(6)])
    if nlp.star:
        x0 = np.concatenate([x0, [total_time], np.zeros(nlp.num_x - NUM_FREE - 1)])
    return x0


@pytest.fixture(scope="module")
def star() -> TrajectoryNLP:
    return TrajectoryNLP(ExpertConfig(variant="parm_star"), 1, 0)


def test_the_decision_variables_follow_the_variant_and_the_slots():
    assert TrajectoryNLP(ExpertConfig(variant="parm"), 2, 1).num_x == NUM_FREE
    free_space = TrajectoryNLP(ExpertConfig(variant="parm_star"), 0, 0)
    assert free_space.num_x == NUM_FREE + 1  # + T, no planes
    one, two = TrajectoryNLP(ExpertConfig(), 1, 0), TrajectoryNLP(ExpertConfig(), 1, 1)
    per_slot = two.num_x - one.num_x  # the planes of one more slot: (n, d) per segment + the hover's
    assert per_slot > 0 and per_slot % 4 == 0 and one.num_x == NUM_FREE + 1 + per_slot


def test_the_parameters_are_checked(star):
    with pytest.raises(ValueError, match="entries, the NLP expects"):
        star.pack_params(
            np.zeros(3), np.zeros(3), 0.0, GOAL, np.zeros((2, 10, 3)), np.zeros((2, 3)), np.zeros((2, 3))
        )
    parm = TrajectoryNLP(ExpertConfig(variant="parm"), 0, 0)
    with pytest.raises(ValueError, match="PARM needs total_time and planes"):
        _params(parm)


def test_a_solution_reaches_the_goal_within_the_horizon_and_meets_every_constraint(star):
    params = _params(star, slots=1)
    sol = star.solve(_x0(star), params)
    assert sol.status == "optimal", sol.return_status
    assert T_MIN <= sol.x[NUM_FREE] <= T_MAX
    np.testing.assert_allclose(sol.x[12:15], GOAL, atol=0.05)  # q7: the end point, at the goal
    # The constraints at a solution (the solver restarted from this one stops at once).
    out = star.solver(x0=sol.x, p=params, lbx=star.lbx, ubx=star.ubx, lbg=star.lbg, ubg=star.ubg)
    trajectory = slice(0, NUM_FREE + 1)  # the planes' (n, d) may rescale; the trajectory may not
    np.testing.assert_allclose(np.asarray(out["x"]).ravel()[trajectory], sol.x[trajectory], atol=1e-4)
    g = np.asarray(out["g"]).ravel()
    assert np.all(g >= star.lbg - 1e-6) and np.all(g <= star.ubg + 1e-6)


def test_the_cost_is_the_weighted_sum_of_its_terms(star):
    params = _params(star, slots=1)
    sol = star.solve(_x0(star), params)
    jerk, yaw, final, total_t, fov = (float(v) for v in star.cost_terms(sol.x, params))
    w = star.cfg.weights
    total = w.jerk * jerk + w.yaw * yaw + w.final * final + w.time * total_t + w.fov * fov
    assert total == pytest.approx(sol.cost, rel=1e-6, abs=1e-9)
    assert total_t == pytest.approx(sol.x[NUM_FREE])


def test_parm_keeps_the_total_time_it_is_given():
    parm = TrajectoryNLP(ExpertConfig(variant="parm"), 0, 0)
    fixed = {"total_time": 4.0, "planes": np.zeros(0)}
    sol = parm.solve(_x0(parm), _params(parm, **fixed))
    assert sol.status == "optimal", sol.return_status
    _, _, _, total_t, _ = (float(v) for v in parm.cost_terms(sol.x, _params(parm, **fixed)))
    assert total_t == pytest.approx(4.0)


def test_parm_refuses_planes_that_leave_no_room_before_ipopt_runs(star):
    parm = TrajectoryNLP(ExpertConfig(variant="parm"), 1, 0)
    room = np.tile([0.0, 0.0, -1.0, -10.0], PIECES)  # every Bernstein point at z >= -9
    none = np.tile([0.0, 0.0, 1.0, 10.0], PIECES)  # z <= -11, yet the trajectory starts at z = 0
    free, blocked = (_params(parm, slots=1, total_time=3.0, planes=planes) for planes in (room, none))
    assert parm.relaxation_feasible(free) and parm.solve(_x0(parm), free).status == "optimal"
    assert not parm.relaxation_feasible(blocked)
    assert parm.solve(_x0(parm), blocked).status == "infeasible"  # what IPOPT finds, in far longer
    assert star.relaxation_feasible(_params(star, slots=1))  # PARM*'s planes are variables: no LP
