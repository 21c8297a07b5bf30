"""The PettingZoo / Gymnasium face of the simulator: API conformance, determinism, bad input."""

from __future__ import annotations

import math
import pickle
import warnings

import gymnasium
import numpy as np
import pettingzoo
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import api_test, parallel_api_test, render_test

import primer_env
from primer_env.baseline import straight_to_goal
from primer_env.core.deconfliction import PlanStatus
from primer_env.core.trajectory import BOX_SCALE
from primer_env.env import INFO_KEYS

SCENARIOS = [
    {"scenario": "position_exchange"},
    {"scenario": "position_exchange", "num_drones": 1, "num_obstacles": 2},
    {"scenario": "single_trefoil"},
    {"scenario": "random", "num_drones": 3, "num_obstacles": 3},
    {"scenario": "position_exchange", "perception": "oracle", "deconfliction": False},
]


@pytest.mark.parametrize("kwargs", SCENARIOS, ids=lambda k: "-".join(map(str, k.values())))
def test_parallel_api(kwargs: dict) -> None:
    parallel_api_test(primer_env.parallel_env(**kwargs), num_cycles=200)


def test_aec_api_and_render() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Dict observations: PettingZoo's advisory warnings
        api_test(primer_env.env(), num_cycles=100)
    render_test(lambda render_mode=None: primer_env.env(render_mode=render_mode))


def test_single_agent_view_passes_gymnasium_checker() -> None:
    env = gymnasium.make("primer/UAVSingle-v0")
    check_env(env.unwrapped)
    obs, info = env.reset(seed=3)
    assert env.observation_space.contains(obs)
    assert set(info) == set(INFO_KEYS)


def test_registries() -> None:
    env = pettingzoo.make("parallel", "primer/UAVSwarm-v0", num_drones=2)
    assert env.possible_agents == ["drone_0", "drone_1"]
    aec = pettingzoo.make("aec", "primer/UAVSwarm-v0")
    aec.reset(seed=0)
    assert aec.agent_selection == "drone_0"
    assert isinstance(primer_env.raw_env(), pettingzoo.ParallelEnv)


def _rollout(seed: int, steps: int) -> list:
    env = primer_env.parallel_env(
        num_drones=3, num_obstacles=2, terminate_on_collision=False, max_time=1000.0
    )
    rng = np.random.default_rng(seed + 1)
    obs, infos = env.reset(seed=seed)
    trace = [(obs, infos)]
    for _ in range(steps):
        actions = {a: rng.uniform(-0.1, 0.1, 22) for a in env.agents}
        trace.append(env.step(actions))
    return trace


def _equal(a, b) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    if isinstance(a, (tuple, list)):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b, strict=True))
    return bool(np.array_equal(a, b))


def test_determinism_over_300_steps() -> None:
    first, second = _rollout(7, 300), _rollout(7, 300)
    assert _equal(first, second)
    assert not _equal(first[-1][0], _rollout(8, 300)[-1][0])  # the seed matters


def test_infos_are_numeric_with_fixed_keys() -> None:
    env = primer_env.parallel_env()
    _, infos = env.reset(seed=0)
    for _ in range(5):
        for info in infos.values():
            assert tuple(info) == INFO_KEYS
            assert all(isinstance(v, float) for v in info.values())
        _, _, _, _, infos = env.step({a: np.zeros(22) for a in env.agents})


def test_spaces_identical_objects_and_obs_in_space() -> None:
    env = primer_env.parallel_env(num_drones=3, num_obstacles=2, terminate_on_collision=False)
    assert env.observation_space("drone_0") is env.observation_space("drone_2")
    assert env.action_space("drone_1") is env.action_space("drone_1")
    obs, _ = env.reset(seed=0)
    for i, agent in enumerate(env.possible_agents):
        env.action_space(agent).seed(i)
    space = env.observation_space("drone_0")
    for _ in range(20):
        for o in obs.values():
            bad = [k for k in space if not space[k].contains(o[k])]
            assert not bad, {k: (o[k].min(), o[k].max(), np.isnan(o[k]).sum()) for k in bad}
        obs, *_ = env.step({a: env.action_space(a).sample() for a in env.agents})


def test_partial_action_dict_and_ignored_actions() -> None:
    env = primer_env.parallel_env(num_drones=2, num_obstacles=0, backoff_steps=0)
    env.reset(seed=0)
    _, _, _, _, infos = env.step({"drone_0": np.zeros(22)})  # drone_1 does nothing
    assert infos["drone_1"]["plan_status"] == PlanStatus.NONE
    assert infos["drone_0"]["plan_status"] != PlanStatus.NONE


def test_late_plan_is_discarded() -> None:
    env = primer_env.parallel_env(num_drones=1, num_obstacles=0, latency_mode="measured", backoff_steps=0)
    _, infos = env.reset(seed=0)
    statuses = []
    for _ in range(6):
        actions = {}
        if infos["drone_0"]["decision_due"]:
            # Slower than the replanning point allows (the lookahead lags the latency).
            env.set_compute_time("drone_0", infos["drone_0"]["lookahead"] + 0.2)
            actions["drone_0"] = np.full(22, 0.01)
        _, _, _, _, infos = env.step(actions)
        statuses.append(infos["drone_0"]["plan_status"])
    assert PlanStatus.LATE in statuses
    assert env.metrics()["plans_late"] >= 1


@pytest.mark.parametrize("seconds", [0.05, 0.35, 1.0])
def test_a_failed_attempt_occupies_the_planner_for_its_compute_time(seconds: float) -> None:
    env = primer_env.parallel_env(num_drones=1, num_obstacles=0, latency_mode="measured", backoff_steps=0)
    _, infos = env.reset(seed=0)
    assert infos["drone_0"]["decision_due"]
    env.set_compute_time("drone_0", seconds)  # ... and then no action: the planner failed
    _, _, _, _, infos = env.step({})
    assert infos["drone_0"]["plan_status"] == PlanStatus.FAILED
    steps = 1
    while not infos["drone_0"]["decision_due"]:
        _, _, _, _, infos = env.step({})
        steps += 1
    assert steps == max(1, math.ceil(seconds / 0.1 - 1e-9)), steps  # due once the time has passed
    assert env.metrics()["compute_time_median_ms"] == pytest.approx(1e3 * seconds)


def test_fixed_latency_ignores_reported_times_without_an_action() -> None:
    env = primer_env.parallel_env(num_drones=1, num_obstacles=0, backoff_steps=0)
    env.reset(seed=0)
    env.set_compute_time("drone_0", 1.0)
    _, _, _, _, infos = env.step({})
    assert infos["drone_0"]["decision_due"] and infos["drone_0"]["plan_status"] == PlanStatus.NONE


def test_measured_latency_requires_reported_time() -> None:
    env = primer_env.parallel_env(num_drones=1, latency_mode="measured", backoff_steps=0)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="set_compute_time"):
        env.step({"drone_0": np.zeros(22)})


def test_a_step_refused_for_a_missing_compute_time_changes_nothing() -> None:
    env = primer_env.parallel_env(num_drones=3, num_obstacles=0, latency_mode="measured", backoff_steps=0)
    env.reset(seed=0)
    env.set_compute_time("drone_0", 0.05)  # drone_1 and drone_2 lack theirs
    with pytest.raises(ValueError, match=r"missing for \['drone_1', 'drone_2'\]"):
        env.step({a: np.zeros(22) for a in env.agents})
    assert env.swarm.t == 0.0 and not any(env.swarm.decon.busy(i) for i in range(3))
    for agent in ("drone_1", "drone_2"):
        env.set_compute_time(agent, 0.05)
    env.step({a: np.zeros(22) for a in env.agents})  # the corrected retry goes through
    assert env.swarm.decon.submitted.tolist() == [1, 1, 1]


@pytest.mark.parametrize(("latency", "delta_max"), [(0.05, 0.05), (0.03, 0.07), (0.1, 0.0), (0.15, 0.05)])
def test_a_replanning_cycle_takes_its_whole_steps_exactly(latency: float, delta_max: float) -> None:
    """Event times are float sums (decision + latency + delta_max) compared with substep times
    from integer counters: a commit due at the end of a step happens in that step, so the drone
    is due again at the next one, and a commit exactly at the replanning point A is not late."""
    cycle = math.ceil((latency + delta_max) / 0.1 - 1e-9) or 1  # env steps from decision to decision
    timing = {
        "compute_latency": latency,
        "delta_max": delta_max,
        "lookahead_factor": 1.0,
        "lookahead_min": 0.0,
    }
    env = primer_env.parallel_env(num_drones=1, num_obstacles=0, backoff_steps=0, max_time=30.0, **timing)
    env.reset(seed=0)
    due_steps = []
    for k in range(60):
        if env.swarm.due[0]:
            due_steps.append(k)
        env.step({"drone_0": np.r_[np.zeros(21), 1.0]})  # hold position, the longest duration
    assert set(np.diff(due_steps)) == {cycle}, np.diff(due_steps)
    assert env.metrics()["plans_late"] == 0


def test_a_drone_that_arrives_drops_the_plan_it_had_in_flight() -> None:
    """Arrival on the committed plan ends the drone's planning: a plan still computing or in its
    delay check must not commit afterwards and fly the arrived drone away from its goal."""
    from primer_env.core.trajectory import action_from_duration, yaw_rotation

    env = primer_env.parallel_env(scenario="random", num_drones=2, num_obstacles=0, compute_latency=0.4,
                                  backoff_steps=0, max_time=30.0)  # fmt: skip
    env.reset(seed=3)
    swarm = env.swarm

    def towards(i: int, target: np.ndarray, duration: float) -> np.ndarray:
        ctx = swarm.contexts[i]
        action = np.zeros(22)
        action[:15] = np.tile((target - ctx.state.p) @ yaw_rotation(ctx.state.yaw) / 25.0, 5)
        action[21] = action_from_duration(duration)
        return action

    goal, sent_away = swarm.goals[0], False
    for k in range(300):
        actions = {}
        if swarm.due[0] and not swarm.arrived[0]:
            if k == 0:
                actions["drone_0"] = towards(0, goal, 5.0)
            elif not sent_away and np.linalg.norm(swarm.true_pos[0] - goal) < 1.2:
                away = goal + np.array([0.0, 3.0, 0.0])
                actions["drone_0"] = towards(0, away, 3.0)  # still in flight when the drone arrives
                sent_away = True
        if swarm.due[1] and k > 100:
            actions["drone_1"] = towards(1, swarm.goals[1], 5.0)
        env.step(actions)
        if not env.agents:
            break
    assert sent_away and swarm.arrived.all()
    assert np.linalg.norm(swarm.true_pos[0] - goal) < 0.5
    assert env.metrics()["success"] == 1.0


def test_pickle_roundtrip() -> None:
    env = pickle.loads(pickle.dumps(primer_env.parallel_env(num_drones=2)))
    obs, _ = env.reset(seed=0)
    assert set(obs) == {"drone_0", "drone_1"}


def test_rgb_render_shows_a_frame() -> None:
    env = primer_env.parallel_env(render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(5):
        env.step({a: np.zeros(22) for a in env.agents})
    frame = env.render()
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.dtype == np.uint8
    assert frame.std() > 5  # not a blank canvas
    env.close()


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"scenario": "nowhere"}, "scenario"),
        ({"radius": -1.0}, "radius"),
        ({"num_drones": 0}, "num_drones"),
        ({"num_obstacles": -1}, "num_obstacles"),
        ({"decision_dt": 0.015}, "decision_dt"),
        ({"fov_x_deg": 190.0}, "fov_x_deg"),
        ({"max_obstacles": 1, "num_obstacles": 3}, "max_obstacles"),
        ({"latency_mode": "sometimes"}, "latency_mode"),
        ({"delta_max": float("nan")}, "delta_max"),
        ({"track_growth": -0.1}, "track_growth"),
        ({"perception": "psychic"}, "perception"),
        ({"colour": "red"}, "colour"),
        ({"render_mode": "ascii"}, "render_mode"),
        ({"scenario": "single_trefoil", "num_drones": 2}, "single_trefoil"),
        ({"lookahead_max": float("nan")}, "lookahead_max"),
        ({"detection_rate": 1e12}, "detection_rate"),
        ({"detection_rate": float("inf")}, "detection_rate"),
        ({"deconfliction": "no"}, "deconfliction"),
        ({"share_obstacles": "false"}, "share_obstacles"),
        ({"terminate_on_collision": None}, "terminate_on_collision"),
        ({"backoff_steps": True}, "backoff_steps"),
    ],
)
def test_bad_constructor_arguments(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        primer_env.parallel_env(**kwargs)


def test_track_growth_grows_the_boxes_of_lost_obstacles_only() -> None:
    """A narrow camera loses the obstacles now and then: each known obstacle's observed box is the
    true one grown by 2 x track_growth x the age of its track; nothing else in the observation
    changes."""
    growth = 0.5
    kwargs = {"num_drones": 3, "num_obstacles": 2, "fov_x_deg": 20.0, "fov_y_deg": 20.0, "max_time": 4.0}
    plain = primer_env.parallel_env(**kwargs)
    grown = primer_env.parallel_env(**kwargs, track_growth=growth)
    plain.reset(seed=3)
    grown.reset(seed=3)
    oldest = 0.0
    while plain.agents:
        obs, obs_grown = plain.step({})[0], grown.step({})[0]
        swarm = grown.unwrapped.swarm
        ages = swarm.perception.age(swarm.t)
        for i, agent in enumerate(plain.agents):
            a, b = obs[agent], obs_grown[agent]
            for key in ("obstacles_mask", "agents", "agents_mask", "own"):
                np.testing.assert_array_equal(a[key], b[key])
            np.testing.assert_array_equal(a["obstacles"][:, :30], b["obstacles"][:, :30])
            known = a["obstacles_mask"] > 0
            grew = (b["obstacles"][known, 30:] - a["obstacles"][known, 30:]) * BOX_SCALE
            age = ages[i][np.isfinite(ages[i])]
            np.testing.assert_allclose(np.sort(grew[:, 0]), np.sort(2.0 * growth * age), atol=1e-5)
            np.testing.assert_allclose(grew, np.repeat(grew[:, :1], 3, axis=1), atol=1e-6)
            oldest = max(oldest, float(age.max(initial=0.0)))
    assert oldest > 0.5  # some track did go stale


@pytest.mark.parametrize(
    ("action", "message"),
    [
        (np.zeros(21), r"shape \(22,\)"),
        (np.full(22, np.nan), "finite"),
        (np.r_[np.zeros(21), np.inf], "finite"),
        (np.full(22, 1.5), r"\[-1, 1\]"),
    ],
)
def test_bad_actions(action: np.ndarray, message: str) -> None:
    env = primer_env.parallel_env()
    env.reset(seed=0)
    with pytest.raises(ValueError, match=message) as err:
        env.step({"drone_0": action})
    assert "drone_0" in str(err.value)


def test_unknown_agent_in_actions() -> None:
    env = primer_env.parallel_env()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="drone_9"):
        env.step({"drone_9": np.zeros(22)})


def test_episode_ends_for_all_drones_at_once() -> None:
    env = primer_env.parallel_env(num_drones=2, num_obstacles=0, max_time=1.0)
    env.reset(seed=0)
    steps = 0
    while env.agents:
        _, _, terms, truncs, _ = env.step({})
        steps += 1
    assert steps == 10 and all(truncs.values()) and not any(terms.values())
    with pytest.raises(RuntimeError, match="reset"):
        env.step({})


def _straight_flight_collisions(seed: int, **fields) -> tuple[float, float]:
    """Drone-obstacle and stale-track collision counts of a straight flight through the trefoil."""
    fields = {"scenario": "single_trefoil", "max_time": 8.0, "terminate_on_collision": False, **fields}
    env = primer_env.parallel_env(**fields)
    obs, infos = env.reset(seed=seed)
    while env.agents:
        due = [a for a in env.agents if infos[a]["decision_due"]]
        obs, _, _, _, infos = env.step({a: straight_to_goal(obs[a]) for a in due})
    metrics = env.metrics()
    return metrics["collisions_drone_obstacle"], metrics["collisions_stale_track"]


def test_stale_track_collisions_are_those_with_an_obstacle_the_camera_lost() -> None:
    """Seed 3 flies straight into the trefoil with it in view: no collision is stale. With a camera
    that sees nothing (0.05 m deep) every one is; with perfect knowledge none is."""
    hits, stale = _straight_flight_collisions(3)
    assert hits > 0 and stale == 0
    hits, stale = _straight_flight_collisions(3, fov_depth=0.05)
    assert hits > 0 and stale == hits
    hits, stale = _straight_flight_collisions(3, perception="oracle", fov_depth=0.05)
    assert hits > 0 and stale == 0


@pytest.mark.parametrize("seed", [np.int64(3), np.uint32(3), np.int8(3)])
def test_numpy_integer_seeds_are_accepted_and_equal_python_ones(seed):
    a, b = primer_env.parallel_env(), primer_env.parallel_env()
    obs_a, _ = a.reset(seed=seed)
    obs_b, _ = b.reset(seed=3)
    np.testing.assert_array_equal(obs_a["drone_0"]["own"], obs_b["drone_0"]["own"])
    single = gymnasium.make("primer/UAVSingle-v0")
    single.reset(seed=seed)


@pytest.mark.parametrize("seed", [1.5, "3", True, -1, np.float64(2.0)])
def test_a_seed_that_is_not_a_non_negative_integer_is_named(seed):
    with pytest.raises((TypeError, ValueError), match="seed must be a non-negative integer"):
        primer_env.parallel_env().reset(seed=seed)


@pytest.mark.parametrize("actions", [None, [np.zeros(22)], np.zeros(22), "drone_0"])
def test_actions_that_are_not_a_dict_are_named(actions):
    env = primer_env.parallel_env()
    env.reset(seed=0)
    with pytest.raises(TypeError, match="actions must be a dict"):
        env.step(actions)
