"""PARM / PARM* on seeded random scenes: limits, start state, clearance, FOV term, statuses."""

from __future__ import annotations

import functools

import numpy as np
import pytest

import primer_env
from experts import Expert, ExpertConfig
from experts.scene import scene_from_observation
from primer_env.core.metrics import DynamicLimits
from primer_env.core.trajectory import NUM_SEG, Trajectory

NUM_SCENES = 30
LIMITS = DynamicLimits()  # v 2, a 10, j 30, yaw rate 6.28
REL_TOL = 1e-3


@functools.cache
def expert(variant: str) -> Expert:
    return Expert(ExpertConfig(variant=variant))


@functools.cache
def scene(seed: int):
    """A random scene: 1-2 obstacles, 0-2 other drones that have moved a little; drone 0's view."""
    rng = np.random.default_rng(seed)
    env = primer_env.parallel_env(
        scenario="random",
        num_drones=int(rng.integers(1, 4)),
        num_obstacles=int(rng.integers(1, 3)),
        perception="oracle",
        deconfliction=False,
        terminate_on_collision=False,
    )
    obs, _ = env.reset(seed=seed)
    for _ in range(int(rng.integers(0, 8))):
        obs, *_ = env.step({a: rng.uniform(-0.02, 0.02, 22) for a in env.agents})
    return env, obs["drone_0"]


def _world_trajectory(env, action) -> Trajectory:
    ctx = env.unwrapped.swarm.contexts[0]
    return Trajectory.from_action(action, ctx.state, ctx.t_a)


@functools.cache
def labels(variant: str) -> dict[int, object]:
    return {seed: expert(variant).solve(scene(seed)[1]) for seed in range(NUM_SCENES)}


@pytest.mark.parametrize("variant", ["parm", "parm_star"])
def test_optimal_trajectories_respect_limits_start_and_clearance(variant: str) -> None:
    solved = 0
    for seed, label in labels(variant).items():
        env, _ = scene(seed)
        swarm = env.unwrapped.swarm
        for (action,) in zip(label.actions if label.status == "optimal" else [], strict=False):
            solved += 1
            traj = _world_trajectory(env, action)
            ctx = swarm.contexts[0]
            # Start state: p, v, a, yaw, yaw rate of the replanning point.
            s0 = traj.sample([ctx.t_a])
            for got, want in ((s0.p[0], ctx.state.p), (s0.v[0], ctx.state.v), (s0.a[0], ctx.state.a)):
                np.testing.assert_allclose(got, want, atol=1e-9)
            assert s0.yaw[0] == pytest.approx(ctx.state.yaw) and s0.yaw_rate[0] == pytest.approx(
                ctx.state.yaw_rate
            )
            # Limits, per world axis, at 100+ samples per segment.
            t = ctx.t_a + np.linspace(0.0, traj.duration, 100 * NUM_SEG + 1)
            s = traj.sample(t)
            for values, limit in (
                (s.v, LIMITS.v),
                (s.a, LIMITS.a),
                (s.j, LIMITS.j),
                (s.yaw_rate, LIMITS.yaw_rate),
            ):
                assert np.abs(values).max() <= limit * (1 + REL_TOL), (seed, limit)
            # Clear of every obstacle's true box inflated by the drone (centre distance per axis),
            # over the 6 s horizon (the trajectory hovers after its end).
            th = ctx.t_a + np.linspace(0.0, 6.0, 1201)
            p = traj.sample(th).p
            obstacles = swarm.obstacles
            reach = (obstacles.size + env.unwrapped.config.drone_size) / 2.0
            gap = np.abs(p[:, None, :] - obstacles.position(th))
            assert not np.any(np.all(gap < reach[None], axis=-1)), f"seed {seed}: hits an obstacle"
    # Most scenes give an optimal trajectory (PARM's fixed planes and time make it more brittle).
    assert solved >= (0.9 if variant == "parm_star" else 0.75) * NUM_SCENES


def test_success_rate_and_parm_star_is_no_worse() -> None:
    star, parm = labels("parm_star"), labels("parm")
    assert sum(lab.status == "optimal" for lab in star.values()) >= 0.9 * NUM_SCENES
    both = [s for s in range(NUM_SCENES) if star[s].ok and parm[s].ok]
    better = [s for s in both if star[s].costs[0] <= parm[s].costs[0] + 1e-6]
    print(f"PARM* cost <= PARM cost in {len(better)}/{len(both)} scenes where both succeed")
    assert len(both) >= NUM_SCENES // 2 and len(better) >= 0.7 * len(both)


def test_fov_term_prefers_keeping_the_obstacles_in_view() -> None:
    """Same path, two yaws: looking at the two obstacles beats looking away (computed both)."""
    _, obs = scene(3)
    ex = expert("parm_star")
    sc = scene_from_observation(obs)
    nlp = ex.nlp(*sc.shape)
    ctrl, half, speed = ex.slot_data(sc)
    params = nlp.pack_params(sc.start.v, sc.start.a, sc.start.yaw_rate, sc.goal, ctrl, half, speed)
    toward = np.arctan2(sc.obstacle_ctrl[0, 5, 1], sc.obstacle_ctrl[0, 5, 0])
    free = np.linspace(0.2, 1.0, 5)[:, None] * np.array([1.0, 0.0, 0.0])
    n_planes = nlp.num_x - 22
    fov = {}
    for name, yaw in (("toward", toward), ("away", toward + np.pi)):
        x = np.concatenate([free.ravel(), np.full(6, yaw), [3.0], np.zeros(n_planes)])
        fov[name] = float(nlp.cost_terms(x, params)[4])
    assert fov["toward"] < fov["away"]  # lower cost = better: in view the cubed term is negative


def test_the_elliptic_fov_term_counts_an_obstacle_above_the_view_as_out_of_it() -> None:
    """A drone hovering 1.5 m below and 2 m behind an obstacle, looking at it (elevation 37 deg):
    inside the circular cone (half-angle 38 deg), above the 47 deg frustum. With ``elliptic_fov``
    the term pays for it; level with the camera both terms agree."""
    terms = {}
    for fov_y in (None, 47.0):
        ex = Expert(ExpertConfig(elliptic_fov=fov_y is not None))
        nlp = ex.nlp(1, 0)
        x = np.concatenate([np.zeros(15), np.zeros(6), [3.0], np.zeros(nlp.num_x - 22)])
        for name, height in (("above", 1.5), ("level", 0.0)):
            ctrl = np.tile([2.0, 0.0, height], (1, 10, 1))  # a resting obstacle
            params = nlp.pack_params(
                np.zeros(3), np.zeros(3), 0.0, np.zeros(3), ctrl, np.full((1, 3), 0.3), np.zeros((1, 3))
            )
            terms[fov_y, name] = float(nlp.cost_terms(x, params)[4])
    assert terms[None, "above"] < 0.0 < terms[47.0, "above"]
    assert terms[47.0, "level"] == pytest.approx(terms[None, "level"], rel=1e-6)
    assert terms[None, "level"] < 0.0


@pytest.mark.parametrize(
    "obs",
    [
        {"own": np.zeros(11)},
        {
            "own": np.zeros(10),
            "obstacles": np.zeros((4, 33)),
            "obstacles_mask": np.zeros(4),
            "agents": np.zeros((4, 33)),
            "agents_mask": np.zeros(4),
        },
        {
            "own": np.full(11, np.nan),
            "obstacles": np.zeros((4, 33)),
            "obstacles_mask": np.zeros(4),
            "agents": np.zeros((4, 33)),
            "agents_mask": np.zeros(4),
        },
        "not an observation",
    ],
)
def test_bad_observation_gives_an_error_label(obs) -> None:
    label = expert("parm").solve(obs)
    assert label.status == "error" and label.message and label.actions.shape == (0, 22)


def test_infeasible_scene_is_reported() -> None:
    """A drone moving at 9 m/s (limit 2) cannot satisfy the velocity limit at its start.

    (How fast it is reported is a benchmark figure, not asserted here: timed tests flake on a
    shared machine.)
    """
    _, obs = scene(0)
    bad = {k: np.array(v, copy=True) for k, v in obs.items()}
    bad["own"][0:3] = 0.9  # 9 m/s on each axis
    # The CPU budget is lifted: on a slow or busy machine a guess can reach the default 1 s before
    # IPOPT proves it infeasible, and what is tested is that it does prove it.
    label = Expert(ExpertConfig(variant="parm_star", max_cpu_time=60.0, deadline=600.0)).solve(bad)
    assert label.status == "infeasible" and not label.ok
    assert all(s == "infeasible" for s in label.statuses)  # every guess ends infeasible, none times out
    assert np.all(np.isfinite(label.actions)) and np.all(np.isfinite(label.costs))


def test_the_k_trajectories_of_a_label_are_k_distinct_ones_or_it_says_why() -> None:
    from experts.expert import DISTINCT_M, distinct

    label = Expert(ExpertConfig(variant="parm_star", num_trajs=6)).solve(scene(3)[1])
    assert label.ok
    for i in range(len(label.actions)):
        for j in range(i):
            assert distinct(label.actions[i], label.actions[j]), (i, j)
    assert (len(label.actions) == 6) == (label.fewer == ""), label.fewer
    if label.fewer:
        assert f"{len(label.actions)} distinct trajectories of the 6 asked" in label.fewer
        assert f"within {DISTINCT_M} m" in label.fewer


def test_distinct_means_a_control_point_or_the_total_time_apart() -> None:
    from experts.expert import DISTINCT_M, DISTINCT_TIME, distinct
    from primer_env.core.trajectory import POS_SCALE, action_from_duration

    a = np.zeros(22)
    a[21] = action_from_duration(3.0)
    near, far, later = a.copy(), a.copy(), a.copy()
    near[3:6] += 0.5 * DISTINCT_M / POS_SCALE / np.sqrt(3)  # q4 moved by half the threshold
    far[12] += 2 * DISTINCT_M / POS_SCALE  # q7 moved by twice it
    later[21] = action_from_duration(3.0 + 2 * DISTINCT_TIME)
    assert not distinct(a, a) and not distinct(a, near)
    assert distinct(a, far) and distinct(a, later)


def test_a_call_returns_timeout_at_its_deadline_while_a_new_shape_is_still_being_built() -> None:
    _, obs = scene(0)
    fresh = Expert(ExpertConfig(variant="parm_star"))
    label = fresh.solve(obs, deadline=0.05)
    assert label.status == "timeout" and "deadline" in label.message and label.actions.shape == (0, 22)
    worker_build = fresh._worker.run(lambda: fresh.nlp(*scene_from_observation(obs).shape), 1e9)
    assert label.solve_time < worker_build.build_seconds  # it did not wait for the build
    assert fresh.solve(obs).ok  # the build went on and the next call uses it


def test_the_deadline_stops_the_search_between_and_during_solves() -> None:
    _, obs = scene(3)
    ready = Expert(ExpertConfig(variant="parm_star", num_trajs=6, extra_guesses=6))
    full = ready.solve(obs, deadline=600.0)
    assert len(full.statuses) > 1
    first = ready._nlps[scene_from_observation(obs).shape]
    cut = ready.solve(obs, deadline=1e-4)
    assert cut.status == "timeout" and cut.statuses[-1] == "timeout" and "Deadline_Reached" in cut.message
    assert len(cut.statuses) < len(full.statuses) and ready._nlps[scene_from_observation(obs).shape] is first


@pytest.mark.parametrize("deadline", [0, -1.0, float("nan"), "1", True])
def test_a_bad_deadline_is_named(deadline) -> None:
    with pytest.raises(ValueError, match="deadline"):
        expert("parm").solve(scene(0)[1], deadline=deadline)


def test_a_mask_that_is_neither_0_nor_1_is_an_error_not_a_dropped_slot() -> None:
    _, obs = scene(0)
    bad = {k: np.array(v, copy=True) for k, v in obs.items()}
    bad["obstacles_mask"][0] = 0.5
    label = expert("parm").solve(bad)
    assert label.status == "error" and "obstacles_mask" in label.message and "0 or 1" in label.message
