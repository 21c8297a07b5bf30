import numpy as np
import pytest

import primer_env
from experts.config import ExpertConfig
from experts.expert import Expert
from experts.scene import scene_from_observation
from experts.selection import (
    PENALTY,
    SNAP_RAMP,
    Repairs,
    evaluate,
    retimed,
    select,
    select_checked,
    snapped_to_goal,
)
from primer_env.core.trajectory import POS_SCALE

CFG = ExpertConfig(variant="parm_star", num_trajs=2)


@pytest.fixture(scope="module")
def scene():
    env = primer_env.parallel_env(scenario="random", num_drones=2, num_obstacles=2)
    obs, _ = env.reset(seed=3)
    return obs["drone_0"], Expert(CFG).solve(obs["drone_0"])


def test_cost_matches_the_experts_objective(scene):
    obs, label = scene
    assert label.ok
    scores = evaluate(obs, label.actions, CFG)
    np.testing.assert_allclose(scores.cost, label.costs, rtol=0.02)
    assert np.all(scores.collision == 0) and np.all(scores.violation == 0)


def test_the_elliptic_fov_term_is_scored_like_the_elliptic_expert():
    """With ``elliptic_fov`` the selection scores the elliptic expert's objective, not the circular."""
    env = primer_env.parallel_env(scenario="single_trefoil", perception="oracle")
    obs = env.reset(seed=3)[0]["drone_0"]  # the trefoil's track moves up and down
    elliptic = ExpertConfig(variant="parm_star", num_trajs=2, elliptic_fov=True)
    label = Expert(elliptic).solve(obs)
    assert label.ok
    scores = evaluate(obs, label.actions, elliptic)
    # The best solution's cost as the NLP has it; a second, distinct one lies where the FOV term is
    # large and the selection's 25 samples and the NLP's 29 Simpson points differ by more.
    assert scores.cost[0] == pytest.approx(label.costs[0], rel=0.02)
    circular = evaluate(obs, label.actions, CFG)
    assert np.all(np.abs(scores.cost - circular.cost) > 0.02 * np.abs(scores.cost))


def test_the_expert_beats_noise_and_the_best_is_chosen(scene):
    obs, label = scene
    noise = np.random.default_rng(0).uniform(-0.3, 0.3, (4, 22))
    candidates = np.vstack([noise[:2], label.actions[:1], noise[2:]])
    assert evaluate(obs, candidates, CFG).best == 2
    np.testing.assert_array_equal(select(obs, candidates, CFG), label.actions[0])


def test_a_colliding_candidate_is_penalized():
    env = primer_env.parallel_env(scenario="single_trefoil", perception="oracle")
    obs, _ = env.reset(seed=0)
    obs = obs["drone_0"]
    # Hold every free control point at the (known) obstacle's current centre: a collision.
    ctrl = obs["obstacles"][0, :3] * 25.0  # the obstacle's centre now, frame f
    into = np.zeros(22)
    into[:15] = np.tile(ctrl, 5) / 25.0
    into[21] = -0.5
    hit = evaluate(obs, into[None], CFG)
    assert hit.collision[0] > 0 and hit.score[0] >= PENALTY * hit.collision[0]
    away = into.copy()
    away[:15] = np.tile(-ctrl / np.linalg.norm(ctrl), 5) / 25.0  # 1 m the other way
    assert evaluate(obs, away[None], CFG).collision[0] == 0


def test_bad_actions(scene):
    obs, _ = scene
    with pytest.raises(ValueError, match="shape"):
        evaluate(obs, np.zeros((0, 22)))
    with pytest.raises(ValueError, match="within"):
        evaluate(obs, np.full((1, 22), 2.0))


def test_a_too_fast_candidate_is_offered_slowed_down(scene):
    obs, label = scene
    fast = retimed(label.actions[:1], np.array([0.6]))  # 40 % less time: over the limits
    assert evaluate(obs, fast, CFG).violation[0] > 0
    chosen = select(obs, fast, CFG)
    assert chosen[21] > fast[0, 21]  # more time than proposed
    assert evaluate(obs, chosen[None], CFG).violation[0] < evaluate(obs, fast, CFG).violation[0]
    np.testing.assert_array_equal(chosen[:21], fast[0, :21])


def test_a_feasible_candidate_beats_a_cheaper_one_over_a_limit(scene):
    obs, label = scene
    over = label.actions[0].copy()
    over[21] = 1.0  # at T_MAX: no slower copy can bring it within the limits
    over[4] += 0.05  # a kink: over the limits
    stay = np.zeros(22)
    stay[21] = 1.0  # a hover: within every limit, far from the goal
    scores = evaluate(obs, np.stack([over, stay]), CFG)
    assert scores.violation[0] > 0 and scores.violation[1] == 0 and not scores.collision.any()
    assert scores.score[0] < scores.score[1]  # on the penalized score alone the kink would win
    choice = select_checked(obs, np.stack([over, stay]), CFG)
    assert choice.feasible
    np.testing.assert_array_equal(choice.action, stay)


def test_snapping_moves_the_end_point_onto_the_goal_along_a_ramp(scene):
    obs, label = scene
    sc = scene_from_observation(obs)
    short = label.actions[:1].copy()
    short[:, :15] *= 0.8  # every free point pulled toward the start: the end misses the goal
    snapped = snapped_to_goal(sc, short)
    free = short[0, :15].reshape(5, 3) * POS_SCALE
    moved = snapped[0, :15].reshape(5, 3) * POS_SCALE
    np.testing.assert_allclose(moved[-1], sc.goal, atol=1e-9)
    miss = sc.goal - free[-1]
    np.testing.assert_allclose(moved - free, SNAP_RAMP[:, None] * miss[None], atol=1e-9)
    np.testing.assert_array_equal(snapped[0, 15:], short[0, 15:])  # yaw and time untouched
    # The expert's own solutions end on the goal, within a couple of centimetres (the final term
    # is a cost, not a constraint): snapping moves them by no more than that.
    expert_miss = np.linalg.norm(label.actions[:, 12:15] * POS_SCALE - sc.goal, axis=1).max()
    assert expert_miss < 0.02
    change = np.abs(snapped_to_goal(sc, label.actions) - label.actions).max() * POS_SCALE
    assert change <= expert_miss + 1e-9


def test_retiming_speeds_up_a_slow_candidate_to_its_limits(scene):
    obs, label = scene
    slow = retimed(label.actions[:1], np.array([1.5]))  # half as slow again: below every limit
    ratio = evaluate(obs, slow, CFG).peak_ratio[0]
    assert ratio < 0.9
    np.testing.assert_array_equal(select(obs, slow, CFG), slow[0])  # not offered faster
    fast = select_checked(obs, slow, CFG, Repairs(retime=True))
    assert fast.feasible and fast.action[21] < slow[0, 21]
    assert evaluate(obs, fast.action[None], CFG).peak_ratio[0] > ratio


def test_snapped_candidates_fall_back_to_the_originals_when_none_is_feasible():
    env = primer_env.parallel_env(scenario="single_trefoil", perception="oracle")
    obs, _ = env.reset(seed=0)
    obs = {k: np.array(v, copy=True) for k, v in obs["drone_0"].items()}
    goal = scene_from_observation(obs).goal
    obs["obstacles"][0, :30] = np.tile(goal / POS_SCALE, 10)  # an obstacle parked on the goal
    half = np.zeros((1, 22))  # a straight line half way to the goal, in the longest time
    half[0, :15] = (SNAP_RAMP[:, None] * goal[None] / 2.0 / POS_SCALE).ravel()
    half[0, 21] = 1.0
    assert evaluate(obs, snapped_to_goal(scene_from_observation(obs), half), CFG).collision[0] > 0
    pick = select_checked(obs, half, CFG, Repairs(snap_to_goal=True))
    assert pick.feasible
    np.testing.assert_array_equal(pick.action, half[0])


def test_a_feasible_snapped_candidate_is_the_one_flown(scene):
    obs, label = scene
    sc = scene_from_observation(obs)
    short = label.actions[:1].copy()
    short[:, :15] *= 0.95  # ends 5 % short of the goal
    assert np.linalg.norm(short[0, 12:15] * POS_SCALE - sc.goal) > 0.1
    pick = select_checked(obs, short, CFG, Repairs(snap_to_goal=True))
    assert pick.feasible
    np.testing.assert_allclose(pick.action[12:15] * POS_SCALE, sc.goal, atol=1e-9)


def test_shrinking_makes_a_copy_that_needs_more_than_t_max_feasible():
    env = primer_env.parallel_env(scenario="single_trefoil", perception="oracle")
    obs, _ = env.reset(seed=0)  # at rest, 8.5 m from the goal
    obs = {k: np.array(v, copy=True) for k, v in obs["drone_0"].items()}
    obs["obstacles"][0, :30] = np.tile(np.array([-20.0, -20.0, 0.0]) / POS_SCALE, 10)  # far away
    goal = scene_from_observation(obs).goal
    far = np.zeros((1, 22))  # a straight line 30 % past the goal in the longest time: too fast
    far[0, :15] = (SNAP_RAMP[:, None] * 1.3 * goal[None] / POS_SCALE).ravel()
    far[0, 21] = 1.0
    assert evaluate(obs, far, CFG).violation[0] > 0
    assert not select_checked(obs, far, CFG, Repairs(retime=True)).feasible
    pick = select_checked(obs, far, CFG, Repairs(retime=True, shrink=True))
    assert pick.feasible and pick.action[21] == pytest.approx(1.0)
    factor = pick.action[:15] @ far[0, :15] / (far[0, :15] @ far[0, :15])
    assert 0.5 < factor < 1.0
    np.testing.assert_allclose(pick.action[:15], factor * far[0, :15], atol=1e-12)


def _crossing_obs(x_cross: float) -> dict:
    """A drone at rest, goal 2 m ahead; a 0.5 m box crossing the x axis at ``x_cross`` at t = 5 s."""
    from primer_env.core.trajectory import BOX_SCALE, GOAL_SCALE
    from primer_env.observation import FIT_TIMES, OWN_DIM, fit_ctrl

    own = np.zeros(OWN_DIM)
    own[7:10] = np.array([2.0, 0.0, 0.0]) / GOAL_SCALE
    own[10] = 1.0
    centres = np.array([[x_cross, -5.0 + t, 0.0] for t in FIT_TIMES])
    obstacles = np.zeros((1, 33))
    obstacles[0, :30] = (fit_ctrl(centres) / POS_SCALE).ravel()
    obstacles[0, 30:] = 0.5 / BOX_SCALE
    return {"own": own, "obstacles": obstacles, "obstacles_mask": np.ones(1),
            "agents": np.zeros((1, 33)), "agents_mask": np.zeros(1)}  # fmt: skip


def test_the_hover_after_the_end_is_kept_clear_of_obstacles():
    from primer_env.core.trajectory import action_from_duration

    straight = np.zeros(22)  # to the goal in 2.5 s, then hovering there: the box arrives at 5 s
    straight[0:15:3] = np.linspace(0.4, 2.0, 5) / POS_SCALE
    straight[21] = action_from_duration(2.5)
    assert evaluate(_crossing_obs(2.0), straight[None], CFG).collision[0] > 0
    assert not select_checked(_crossing_obs(2.0), straight[None], CFG).feasible
    assert evaluate(_crossing_obs(5.0), straight[None], CFG).collision[0] == 0


def test_the_jerk_term_is_scored_like_the_experts():
    from primer_env.core.cost import CostWeights

    cfg = ExpertConfig(weights=CostWeights(jerk=1.0))
    obs = _crossing_obs(5.0)
    label = Expert(cfg).solve(obs)
    assert label.ok
    with_jerk, without = (
        evaluate(obs, label.actions[:1], cfg).cost[0],
        evaluate(obs, label.actions[:1]).cost[0],
    )
    np.testing.assert_allclose(with_jerk, label.costs[0], rtol=0.02)
    assert with_jerk > without + 1.0  # the term is there, not a rounding of the others


def test_testing_only_the_pick_between_samples_picks_as_testing_every_candidate():
    """The selection tests the time between samples only on the candidates it tries, best first:
    the pick must be the one that ranking with every candidate tested gives, including where the
    samples alone would have picked another (a pass between samples)."""
    from experts.selection import _measure, _ranked, _verified_best

    env = primer_env.parallel_env(
        scenario="position_exchange", num_drones=6, num_obstacles=3, perception="oracle"
    )
    rng = np.random.default_rng(2)
    checked = differs = 0
    for seed in range(4):
        obs, _ = env.reset(seed=seed)
        for agent_obs in obs.values():
            scene = scene_from_observation(agent_obs)
            actions = np.clip(rng.normal(0.0, 0.4, (24, 22)), -1.0, 1.0)
            targets = np.concatenate([agent_obs["obstacles"][:2, :3], agent_obs["agents"][:2, :3]])
            for k, target in enumerate(targets):  # some through or past the nearest boxes
                actions[k, :15] = np.clip(np.tile(target, 5) + rng.normal(0.0, 0.1, 15), -1.0, 1.0)
            sampled = _measure(scene, actions, CFG, between=False)
            best, measured = _verified_best(scene, actions, sampled, CFG)
            assert best == _ranked(_measure(scene, actions, CFG)).best
            assert measured.collision[best] == _measure(scene, actions[best : best + 1], CFG).collision[0]
            checked += 1
            differs += best != _ranked(sampled).best
    assert checked == 24 and differs >= 1, differs


def _obs_with_boxes(paths: list) -> dict:
    """A drone at rest, goal 2 m ahead; 0.5 m boxes whose centres follow ``paths`` (t -> xyz)."""
    from primer_env.core.trajectory import BOX_SCALE, GOAL_SCALE
    from primer_env.observation import FIT_TIMES, OWN_DIM, fit_ctrl

    own = np.zeros(OWN_DIM)
    own[7:10] = np.array([2.0, 0.0, 0.0]) / GOAL_SCALE
    own[10] = 1.0
    obstacles = np.zeros((len(paths), 33))
    for row, path in zip(obstacles, paths, strict=True):
        row[:30] = (fit_ctrl(np.array([path(t) for t in FIT_TIMES])) / POS_SCALE).ravel()
        row[30:] = 0.5 / BOX_SCALE
    return {"own": own, "obstacles": obstacles, "obstacles_mask": np.ones(len(paths)),
            "agents": np.zeros((1, 33)), "agents_mask": np.zeros(1)}  # fmt: skip


def test_a_start_inside_a_box_excuses_that_box_only():
    from primer_env.core.trajectory import action_from_duration

    leaving = lambda t: [0.0, -2.0 * t, 0.0]  # noqa: E731 - on the drone now, gone in 0.25 s
    straight = np.zeros(22)  # to the goal in 2.5 s
    straight[0:15:3] = np.linspace(0.4, 2.0, 5) / POS_SCALE
    straight[21] = action_from_duration(2.5)
    aside = _obs_with_boxes([leaving, lambda t: [1.0, 3.0, 0.0]])
    assert evaluate(aside, straight[None], CFG).collision[0] > 0  # charged for the box it starts in
    assert select_checked(aside, straight[None], CFG).feasible  # which no candidate can avoid
    ahead = _obs_with_boxes([leaving, lambda t: [1.0, 0.0, 0.0]])  # a second box on the way
    assert not select_checked(ahead, straight[None], CFG).feasible


def test_the_selection_plans_to_the_goal_clipped_to_the_planning_radius():
    from primer_env.core.trajectory import GOAL_SCALE, action_from_duration

    obs = _obs_with_boxes([lambda t: [-5.0, -5.0, 0.0]])
    obs["own"][7:10] = np.array([6.0, 0.0, 0.0]) / GOAL_SCALE
    to_four = np.zeros(22)  # a straight line ending 4 m ahead, at the radius
    to_four[0:15:3] = np.linspace(0.8, 4.0, 5) / POS_SCALE
    to_four[21] = action_from_duration(5.0)
    near = ExpertConfig(variant="parm_star", num_trajs=2, planning_radius=4.0)
    # The end point is on the clipped goal, and 2 m short of the real one: the final term alone differs.
    gap = evaluate(obs, to_four[None], CFG).cost[0] - evaluate(obs, to_four[None], near).cost[0]
    assert gap == pytest.approx(near.weights.final * 2.0**2, rel=1e-6)
    snapped = select(obs, to_four[None] * 0.5, near, Repairs(snap_to_goal=True))
    np.testing.assert_allclose(snapped[12:15] * POS_SCALE, [4.0, 0.0, 0.0], atol=1e-9)


def test_a_candidate_that_pulls_down_harder_than_the_expert_allows_is_a_violation():
    from experts.config import MAX_DOWN_ACC
    from primer_env.core.trajectory import action_from_duration

    obs = _obs_with_boxes([lambda t: [-5.0, -5.0, 0.0]])
    drop = np.zeros(22)  # 1 m straight down in the given time, at rest at both ends
    drop[2:15:3] = np.linspace(-0.2, -1.0, 5) / POS_SCALE
    for duration, pulls_down in ((1.0, True), (3.0, False)):
        drop[21] = action_from_duration(duration)
        scores = evaluate(obs, drop[None], CFG)
        peak_down = -_lowest_vertical_acceleration(obs, drop)
        assert (peak_down > MAX_DOWN_ACC) == pulls_down, peak_down
        assert (scores.violation[0] > 0) == pulls_down, (duration, scores.violation)


def _lowest_vertical_acceleration(obs: dict, action: np.ndarray) -> float:
    """The candidate's lowest vertical acceleration, densely sampled."""
    from primer_env.core.trajectory import Trajectory

    traj = Trajectory.from_action(action, scene_from_observation(obs).start, 0.0)
    return float(traj.sample(np.linspace(0.0, traj.duration * (1 - 1e-12), 2001)).a[:, 2].min())


def test_a_clearance_prefers_room_around_the_obstacles_and_falls_back_without_it():
    from primer_env.core.trajectory import action_from_duration

    straight = np.zeros(22)  # to the goal in 2.5 s, 5 cm outside the box inflated by the margin
    straight[0:15:3] = np.linspace(0.4, 2.0, 5) / POS_SCALE
    straight[21] = action_from_duration(2.5)
    wide = straight.copy()  # bowed 0.3 m away from the box, and slower (so it scores worse)
    wide[1:15:3] = np.array([-0.1, -0.3, -0.3, -0.15, 0.0]) / POS_SCALE
    wide[21] = action_from_duration(4.0)
    obs = _obs_with_boxes([lambda t: [1.0, 0.55, 0.0]])  # inflated half size 0.5 m
    both = np.stack([straight, wide])
    scores = evaluate(obs, both, CFG)
    assert np.all(scores.collision == 0) and scores.score[0] < scores.score[1]
    assert np.array_equal(select_checked(obs, both, CFG).action, straight)

    roomy = select_checked(obs, both, CFG, Repairs(clearance=0.1))
    assert roomy.feasible and np.array_equal(roomy.action, wide)
    # With no candidate clear of the grown box the ordinary pick is flown, still feasible.
    alone = select_checked(obs, straight[None], CFG, Repairs(clearance=0.1))
    assert alone.feasible and np.array_equal(alone.action, straight)
    # prediction_margin makes the same room a requirement: without it the pick is infeasible.
    strict = ExpertConfig(variant="parm_star", num_trajs=2, prediction_margin=0.1)
    assert not select_checked(obs, straight[None], strict).feasible


def test_a_start_within_the_clearance_of_a_box_excuses_nothing():
    """Only the ordinary box excuses a start inside it: 5 cm outside it, inside the box grown by
    the clearance, a pick into the ordinary box stays infeasible (the committed plan is kept)."""
    from primer_env.core.trajectory import action_from_duration

    into = np.zeros(22)  # to the goal in 2.5 s, bowed 0.3 m toward the box
    into[0:15:3] = np.linspace(0.4, 2.0, 5) / POS_SCALE
    into[1:15:3] = np.array([0.2, 0.3, 0.3, 0.15, 0.0]) / POS_SCALE
    into[21] = action_from_duration(2.5)
    obs = _obs_with_boxes([lambda t: [0.6, 0.55, 0.0]])  # its inflated box 5 cm from the start
    assert evaluate(obs, into[None], CFG).collision[0] > 0
    assert not select_checked(obs, into[None], CFG).feasible
    assert not select_checked(obs, into[None], CFG, Repairs(clearance=0.1)).feasible
    # Inside the ordinary box the way out is still excused, with or without the clearance.
    on = _obs_with_boxes([lambda t: [0.0, 0.45, 0.0]])
    for repairs in (Repairs(), Repairs(clearance=0.1)):
        assert select_checked(on, into[None], CFG, repairs).feasible


@pytest.mark.parametrize("value", [-0.1, float("nan"), float("inf")])
def test_a_clearance_must_be_finite_and_not_negative(value):
    with pytest.raises(ValueError, match="clearance must be a finite number >= 0"):
        Repairs(clearance=value)
