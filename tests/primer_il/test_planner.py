"""The student as a planner: the pick among its candidates, and keeping the plan when none is
feasible."""

import numpy as np
import pytest
import torch

import primer_env
from experts.config import ExpertConfig
from experts.expert import Expert
from experts.refinement import Refinement
from experts.selection import Repairs, evaluate, select_checked
from primer_env.core.cost import CostWeights
from primer_il.planner import CLEARANCE, SMOOTHING, StudentPlanner
from primer_il.planners import PlannerConfig, WeightOverrides, build_planner
from primer_il.policy import StudentPolicy

CFG = ExpertConfig(variant="parm_star", num_trajs=1)


@pytest.fixture(scope="module")
def scene():
    """A single-trefoil start with the obstacle known, the expert's answer, and a candidate set
    that runs into the obstacle (every free point at its centre)."""
    env = primer_env.parallel_env(scenario="single_trefoil", perception="oracle")
    obs, _ = env.reset(seed=0)
    o = obs["drone_0"]
    label = Expert(CFG).solve(o)
    into = np.zeros((6, 22))
    into[:, :15] = np.tile(o["obstacles"][0, :3], 5)
    into[:, 21] = np.linspace(-0.8, 0.0, 6)
    return obs, label, into


@pytest.fixture(scope="module")
def policy() -> StudentPolicy:
    torch.manual_seed(0)
    return StudentPolicy().eval()


def test_select_checked_tells_feasible_from_infeasible(scene):
    obs, label, into = scene
    assert label.ok
    ok = select_checked(obs["drone_0"], label.actions, CFG)
    assert ok.feasible
    np.testing.assert_array_equal(ok.action, label.actions[0])
    hit = select_checked(obs["drone_0"], into, CFG)
    assert not hit.feasible and hit.action.shape == (22,)


@pytest.mark.parametrize("keep", [True, False])
def test_the_planner_keeps_its_plan_only_when_asked(scene, policy, keep):
    obs, label, into = scene
    # smoothing=0: the jerk repair would pull these short candidates away from the obstacle; no
    # retiming or snapping either, so that a feasible candidate is flown exactly as proposed.
    planner = StudentPlanner(
        policy, CFG, smoothing=0.0, keep_when_infeasible=keep, retime=False, snap_to_goal=False
    )
    chosen = planner.choose(obs["drone_0"], into)
    assert (chosen is None) == keep
    # A feasible candidate is flown either way.
    np.testing.assert_array_equal(planner.choose(obs["drone_0"], label.actions), label.actions[0])


def test_a_drone_without_a_feasible_candidate_gets_no_action_but_a_compute_time(scene, policy):
    _, _, into = scene
    env = primer_env.parallel_env(scenario="single_trefoil", perception="oracle")
    obs, infos = env.reset(seed=0)
    while not infos["drone_0"]["decision_due"]:
        obs, _, _, _, infos = env.step({})
    planner = StudentPlanner(policy, CFG, smoothing=0.0)
    planner.propose = lambda observations: np.repeat(into[None], len(observations), axis=0)
    assert planner.actions(env, obs, infos) == {}
    assert planner.last_compute_time["drone_0"] > 0.0


def test_a_drone_already_inside_an_inflated_box_flies_the_way_out(scene, policy):
    obs, label, _ = scene
    inside = {k: np.array(v, copy=True) for k, v in obs["drone_0"].items()}
    inside["obstacles"][0, :30] = 0.0  # the obstacle's predicted centre on the drone throughout
    scores = evaluate(inside, label.actions, CFG)
    assert np.all(scores.collision > 0) and np.all(scores.violation == 0)  # within the limits
    assert select_checked(inside, label.actions, CFG).feasible  # the collision is unavoidable
    planner = StudentPlanner(policy, CFG, smoothing=0.0)
    assert planner.choose(inside, label.actions) is not None


def test_the_repairs_reach_the_planner_from_its_config():
    assert build_planner(PlannerConfig()).repairs == Repairs(SMOOTHING, True, True, clearance=CLEARANCE)
    off = build_planner(PlannerConfig(retime=False, snap_to_goal=False, smoothing=0.0, clearance=0.0))
    assert off.repairs == Repairs(0.0, False, False)
    refined = build_planner(PlannerConfig(refine=True, shrink=True, clearance=0.0))
    assert refined.repairs == Repairs(SMOOTHING, True, True, True, Refinement())
    roomy = build_planner(PlannerConfig(clearance=0.1))
    assert roomy.repairs == Repairs(SMOOTHING, True, True, clearance=0.1)


def test_weight_overrides_reach_the_selection_and_the_experts():
    student = build_planner(PlannerConfig(weights=WeightOverrides(time=4.0)))
    assert student.selection_config.weights == CostWeights(time=4.0)
    assert build_planner(PlannerConfig()).selection_config is None  # the selection's own default
    expert = build_planner(PlannerConfig(name="parm_star", weights=WeightOverrides(time=4.0, fov=50.0)))
    assert expert.expert.cfg.weights == CostWeights(time=4.0, fov=50.0)


def test_the_mirror_option_reaches_the_network_from_its_config():
    assert build_planner(PlannerConfig()).network.mirror is True  # what flies by default
    assert build_planner(PlannerConfig(mirror=False)).network.mirror is False


def test_the_elliptic_fov_term_reaches_the_selection_and_the_experts():
    assert build_planner(PlannerConfig()).selection_config is None  # the selection's default: circular
    student = build_planner(PlannerConfig(elliptic_fov=True))
    assert student.selection_config.fov_cone_y == 47.0
    assert student.selection_config.prediction_margin == ExpertConfig().prediction_margin
    expert = build_planner(PlannerConfig(name="parm_star", elliptic_fov=True))
    assert expert.expert.cfg.fov_cone_y == 47.0
    assert build_planner(PlannerConfig(name="parm")).expert.cfg.fov_cone_y is None
    with pytest.raises(ValueError, match="elliptic_fov"):
        build_planner(PlannerConfig(elliptic_fov="maybe"))


def test_a_prediction_margin_reaches_the_selection_and_the_experts():
    student = build_planner(PlannerConfig(prediction_margin=0.0))
    assert student.selection_config.prediction_margin == 0.0
    assert student.selection_config.weights == CostWeights()  # the other settings keep their defaults
    expert = build_planner(PlannerConfig(name="parm_star", prediction_margin=0.3))
    assert expert.expert.cfg.prediction_margin == 0.3
    assert expert.expert.cfg.margin == 0.15  # the yaml's, untouched


def test_companions_add_their_candidates_after_the_main_networks(scene, policy, tmp_path):
    from primer_il import checkpoint

    obs, _, _ = scene
    torch.manual_seed(1)
    other = StudentPolicy().eval()
    alone = StudentPlanner(policy, CFG).propose([obs["drone_0"]])
    with_other = StudentPlanner(policy, CFG, companions=[other])
    both = with_other.propose([obs["drone_0"]])
    k = alone.shape[1]  # K and the K mirrored ones
    assert both.shape == (1, 2 * k, 22)
    np.testing.assert_array_equal(both[:, :k], alone)
    np.testing.assert_array_equal(both[:, k:], StudentPlanner(other, CFG).propose([obs["drone_0"]]))
    path = tmp_path / "other.pt"
    checkpoint.save(path, other)
    loaded = build_planner(PlannerConfig(companions=[str(path)]))
    assert len(loaded.networks) == 2
    assert len(build_planner(PlannerConfig()).networks) == 2  # planner.COMPANIONS: the shipped one
    assert len(build_planner(PlannerConfig(companions=[])).networks) == 1
    with pytest.raises(FileNotFoundError, match=r"missing\.pt"):
        build_planner(PlannerConfig(companions=[str(tmp_path / "missing.pt")]))


def test_solve_processes_reach_an_expert_and_are_refused_for_the_student():
    assert build_planner("parm", solve_processes=2).expert.cfg.solve_processes == 2
    assert build_planner("parm").expert.cfg.solve_processes == 1  # configs/expert/parm.yaml's
    with pytest.raises(ValueError, match="solve_processes=2 set for planner primer"):
        build_planner("primer", solve_processes=2)
