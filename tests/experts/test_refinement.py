import dataclasses

import numpy as np
import pytest

import primer_env
from experts.config import ExpertConfig
from experts.expert import Expert
from experts.refinement import Refinement, refine
from experts.scene import inflated_half_sizes, scene_from_observation
from experts.selection import SNAP_RAMP, Repairs, evaluate, select_checked
from primer_env.core.trajectory import (
    BOX_SCALE,
    GOAL_SCALE,
    POS_SCALE,
    T_MAX,
    T_MIN,
    YAW_SCALE,
    action_from_duration,
)
from primer_env.observation import FIT_TIMES, OWN_DIM, fit_ctrl

TARGET = np.linspace(-0.5, 0.5, 22)


def _bowl(actions):
    """A quadratic bowl around TARGET, everything acceptable."""
    return np.sum((actions - TARGET) ** 2, axis=1), np.ones(len(actions), bool)


def test_the_search_descends_holds_the_end_point_and_repeats_itself():
    start = np.zeros(22)
    found = refine(start, True, _bowl, Refinement(rounds=20))
    assert found is not None
    assert _bowl(found[None])[0][0] < _bowl(start[None])[0][0]
    np.testing.assert_array_equal(found[12:15], start[12:15])  # q7, the end point
    np.testing.assert_array_equal(found, refine(start, True, _bowl, Refinement(rounds=20)))


def test_nothing_is_found_at_a_strict_minimum():
    assert refine(TARGET.copy(), True, _bowl, Refinement()) is None


def test_a_feasible_start_only_moves_to_acceptable_trials():
    def fenced(actions):  # the bowl's centre (a[0] = -0.5) lies beyond a wall at a[0] = 0
        score, _ = _bowl(actions)
        return score, actions[:, 0] >= 0.0

    start = np.full(22, 0.0)
    start[0] = 0.01
    found = refine(start, True, fenced, Refinement(rounds=20, position_step=5.0))
    assert found is not None and found[0] >= 0.0
    # An infeasible start takes any lower score, past the wall too.
    escaped = refine(start, False, fenced, Refinement(rounds=20, position_step=5.0))
    assert escaped is not None and escaped[0] < 0.0


def test_steps_are_the_settings_in_the_actions_units():
    steps = Refinement(position_step=0.25, yaw_step=0.3, time_step=0.57).steps()
    np.testing.assert_allclose(steps[:12], 0.25 / POS_SCALE)
    np.testing.assert_array_equal(steps[12:15], 0.0)  # q7, the end point
    np.testing.assert_allclose(steps[15:21], 0.3 / YAW_SCALE)
    assert steps[21] == pytest.approx(0.57 / ((T_MAX - T_MIN) / 2))


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [({"samples": 0}, "samples"), ({"rounds": 2.5}, "rounds"), ({"position_step": -0.1}, "position_step"),
     ({"time_step": float("nan")}, "time_step"), ({"seed": -1}, "seed"), ({"yaw_step": "0.1"}, "yaw_step"),
     ({"clearance": True}, "clearance")],
)  # fmt: skip
def test_bad_settings_are_refused_by_name(kwargs, name):
    with pytest.raises(ValueError, match=name):
        Refinement(**kwargs)


def test_repairs_take_a_refinement_or_none():
    with pytest.raises(ValueError, match="refine"):
        Repairs(refine=True)


CFG = ExpertConfig(variant="parm_star", num_trajs=1)


def _rough_copy(label_action, time_shift, sigma=0.1, seed=0):
    """A student-like copy of the expert's solution: interior points (``sigma`` m) and total time
    off a little."""
    rough = label_action[None].copy()
    rough[0, :12] += np.random.default_rng(seed).normal(0.0, sigma / POS_SCALE, 12)
    rough[0, 21] += time_shift
    return np.clip(rough, -1.0, 1.0)


def _plain_and_refined(obs, rough):
    """The pick without and with the search (32 trials per round; without its clearance, so that
    both are scored alike)."""
    search = Refinement(samples=32, clearance=0.0)
    plain = select_checked(obs, rough, CFG, Repairs(retime=True))
    refined = select_checked(obs, rough, CFG, Repairs(retime=True, refine=search))
    return plain, refined, evaluate(obs, np.stack([plain.action, refined.action]), CFG)


@pytest.fixture(scope="module")
def flights():
    """The single trefoil (exact predictions) at rest, and after 2.5 s flown by the expert."""
    env = primer_env.parallel_env(scenario="single_trefoil", perception="oracle")
    obs, infos = env.reset(seed=1)
    expert = Expert(CFG)
    at_rest = obs["drone_0"]
    for _ in range(25):
        due = infos["drone_0"]["decision_due"]
        label = expert.solve(obs["drone_0"]) if due else None
        obs, _, _, _, infos = env.step({"drone_0": label.actions[0]} if label and label.ok else {})
    moving = obs["drone_0"]
    return (at_rest, expert.solve(at_rest)), (moving, expert.solve(moving))


def test_the_selection_refines_a_feasible_pick_into_a_lower_feasible_one(flights):
    obs, label = flights[1]
    assert label.ok and label.actions[0, 21] < 0.9  # mid-flight: a shorter plan than T_MAX
    plain, refined, scores = _plain_and_refined(obs, _rough_copy(label.actions[0], 0.05))
    assert plain.feasible and refined.feasible
    assert np.all(scores.collision == 0) and np.all(scores.violation == 0)
    assert scores.score[1] < scores.score[0]


def test_from_rest_the_search_finds_a_feasible_pick_where_the_retimed_copies_exceed_a_limit(flights):
    obs, label = flights[0]
    assert label.ok and label.actions[0, 21] == pytest.approx(1.0)  # T_MAX: the goal at reach's edge
    for seed in range(3):
        rough = _rough_copy(label.actions[0], -0.05, sigma=0.05, seed=seed)
        plain, refined, scores = _plain_and_refined(obs, rough)
        assert not plain.feasible and scores.violation[0] > 0  # from rest, over a limit: a hover
        assert refined.feasible and scores.violation[1] == 0 and scores.collision[1] == 0


def _beside_obs(offset: float) -> dict:
    """A drone at rest, its goal 2 m ahead on x; a still 0.5 m box centred at x = 1 m, ``offset``
    m beyond the edge of its inflated box from the straight path (frame f)."""
    own = np.zeros(OWN_DIM)
    own[7:10] = np.array([2.0, 0.0, 0.0]) / GOAL_SCALE
    obs = {"own": own, "obstacles": np.zeros((1, 33)), "obstacles_mask": np.ones(1),
           "agents": np.zeros((1, 33)), "agents_mask": np.zeros(1)}  # fmt: skip
    obs["obstacles"][0, 30:] = 0.5 / BOX_SCALE
    half = inflated_half_sizes(scene_from_observation(obs), CFG)[0, 1]
    centres = np.array([[1.0, half + offset, 0.0] for _ in FIT_TIMES])
    obs["obstacles"][0, :30] = (fit_ctrl(centres) / POS_SCALE).ravel()
    return obs


def test_with_clearance_the_search_moves_a_pick_away_from_a_predicted_obstacle():
    obs = _beside_obs(0.05)  # clear, but not by 0.1 m more
    straight = np.zeros((1, 22))
    straight[0, :15] = (SNAP_RAMP[:, None] * np.array([2.0, 0.0, 0.0]) / POS_SCALE).ravel()
    straight[0, 21] = action_from_duration(3.0)
    grown = dataclasses.replace(CFG, prediction_margin=CFG.prediction_margin + 0.1)
    assert evaluate(obs, straight, CFG).collision[0] == 0
    assert evaluate(obs, straight, grown).collision[0] > 0
    plain = select_checked(obs, straight, CFG)
    roomy = select_checked(obs, straight, CFG, Repairs(refine=Refinement(samples=32, clearance=0.1)))
    np.testing.assert_array_equal(plain.action, straight[0])
    assert roomy.feasible and not np.array_equal(roomy.action, straight[0])
    assert evaluate(obs, roomy.action[None], grown).collision[0] == 0
    assert evaluate(obs, roomy.action[None], CFG).violation[0] == 0
