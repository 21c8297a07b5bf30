"""The compiled scoring loop against a NumPy reference built from the environment's own functions.

The reference samples each candidate with :class:`primer_env.core.trajectory.Trajectory`, the
obstacles with :class:`primer_env.core.bspline.BSpline`, and takes the FOV term from
``attitude_from_flat``, ``cos_off_axis`` and ``fov_rate``: none of it shares code with the kernel.
The collision is checked against the samples' penetration sum (what the kernel adds at its
samples) and against a dense sampling (what it must find between them).
"""

import numpy as np
import pytest

import primer_env
from experts.config import MAX_DOWN_ACC, ExpertConfig
from experts.scene import inflated_half_sizes, scene_from_observation
from experts.scoring import HOLD_SAMPLES, LIMIT_TOL
from experts.selection import NUM_SAMPLES, PENALTY, evaluate
from primer_env.core.bspline import BSpline
from primer_env.core.camera import attitude_from_flat
from primer_env.core.cost import CostWeights, cos_off_axis, fov_rate
from primer_env.core.trajectory import POS_DEGREE, Trajectory
from primer_env.observation import HORIZON

CFG = ExpertConfig(weights=CostWeights(jerk=0.01), prediction_margin=0.05)  # every term and margin on
DENSE_SAMPLES = 4001
#: Clearance (m) above which a pass between samples must be scored clear: the gap test's
#: uncertainty is far smaller (experts.scoring.GAP_DEPTH).
CLEAR_ENOUGH = 0.02


def reference(obs: dict, actions: np.ndarray, cfg: ExpertConfig) -> dict[str, np.ndarray]:
    scene = scene_from_observation(obs)
    weights = np.ones(NUM_SAMPLES)
    weights[1:-1:2], weights[2:-1:2] = 4.0, 2.0
    weights /= 3.0 * (NUM_SAMPLES - 1)
    slots = [BSpline(c, POS_DEGREE, HORIZON) for c in (*scene.obstacle_ctrl, *scene.agent_ctrl)]
    half = np.concatenate([scene.obstacle_size, scene.agent_size]) / 2 + cfg.drone_size / 2 + cfg.margin
    half[: len(scene.obstacle_size)] += cfg.prediction_margin  # the obstacles' predictions' error
    lim, w = cfg.limits, cfg.weights
    out = {key: [] for key in ("cost", "collision", "violation", "clearance")}
    for action in actions:
        traj = Trajectory.from_action(action, scene.start, 0.0)
        t = np.linspace(0.0, traj.duration, NUM_SAMPLES)
        t[-1] *= 1.0 - 1e-13  # Trajectory.sample holds (zero derivatives) from t = T on
        s = traj.sample(t)
        cost = w.yaw * traj.duration * np.sum(weights * s.yaw_acc**2)
        cost += w.jerk * traj.duration * np.sum(weights * np.sum(s.j**2, axis=1))
        cost += w.final * np.sum((s.p[-1] - scene.goal) ** 2) + w.time * traj.duration
        centres = np.stack([spline(np.minimum(t, HORIZON)) for spline in slots], axis=1) if slots else None
        n_obs = len(scene.obstacle_ctrl)
        if n_obs:
            rot = attitude_from_flat(s.a, s.yaw)
            rate = fov_rate(cos_off_axis(rot, s.p, centres[:, :n_obs]), cfg.fov_x_deg)
            cost += w.fov * traj.duration * np.sum(weights * rate)
        collision, clearance = 0.0, np.inf
        if slots:
            depth = np.min(half[None] - np.abs(s.p[:, None] - centres), axis=-1)
            collision = float(np.sum(np.maximum(depth, 0.0)))
            if traj.duration < HORIZON:  # the hover at the end point, HOLD_SAMPLES times up to 6 s
                held = (
                    traj.duration + (HORIZON - traj.duration) * np.arange(1, HOLD_SAMPLES + 1) / HOLD_SAMPLES
                )
                later = np.stack([spline(held) for spline in slots], axis=1)
                depth = np.min(half[None] - np.abs(s.p[-1][None, None] - later), axis=-1)
                collision += float(np.sum(np.maximum(depth, 0.0)))
            # Dense: the flight and the hover up to the horizon, every 1.5 ms.
            dense = np.linspace(0.0, HORIZON, DENSE_SAMPLES)
            p = traj.sample(np.minimum(dense, traj.duration * (1.0 - 1e-13))).p
            around = np.stack([spline(dense) for spline in slots], axis=1)
            clearance = float(np.max(np.abs(p[:, None] - around) - half[None], axis=-1).min())
        # Frame f is rotated by the unobserved yaw: the horizontal norm and the vertical component
        # are held to the per-axis limits (what the expert's NLP bounds).
        excess = [part / limit - 1.0 for x, limit in ((s.v, lim.v), (s.a, lim.a), (s.j, lim.j))
                  for part in (np.linalg.norm(x[:, :2], axis=1), np.abs(x[:, 2]))]  # fmt: skip
        excess.append(np.abs(s.yaw_rate) / lim.yaw_rate - 1.0)
        excess.append(-s.a[:, 2] / MAX_DOWN_ACC - 1.0)  # the thrust stays upward, as in the NLP
        out["cost"].append(cost)
        out["collision"].append(collision)
        out["clearance"].append(clearance)
        out["violation"].append(sum(float(np.where(e > LIMIT_TOL, e, 0.0).sum()) for e in excess))
    return {k: np.array(v) for k, v in out.items()}


@pytest.mark.parametrize(
    ("scenario", "kwargs"),
    [
        ("single_trefoil", {}),
        ("random", {"num_drones": 3, "num_obstacles": 3}),
        ("position_exchange", {"num_drones": 3}),
        # Many agents, most beyond the candidates' reach (the kernel skips those) and one aimed at.
        ("position_exchange", {"num_drones": 16, "radius": 4.0}),
    ],
)
def test_the_kernel_matches_the_reference(scenario, kwargs):
    env = primer_env.parallel_env(scenario=scenario, perception="oracle", **kwargs)
    obs, _ = env.reset(seed=11)
    rng = np.random.default_rng(5)
    for agent_obs in obs.values():
        actions = np.clip(rng.normal(0.0, 0.4, (8, 22)), -1.0, 1.0)
        if agent_obs["obstacles_mask"][0]:  # one candidate through the nearest obstacle's centre
            actions[0, :15] = np.tile(agent_obs["obstacles"][0, :3], 5)
        if agent_obs["agents_mask"][0]:  # and one through the first agent's
            actions[1, :15] = np.tile(agent_obs["agents"][0, :3], 5)
        got = evaluate(agent_obs, actions, CFG)
        want = reference(agent_obs, actions, CFG)
        for key in ("cost", "violation"):
            np.testing.assert_allclose(getattr(got, key), want[key], rtol=1e-7, atol=1e-9, err_msg=key)
        assert_collision_sound_and_tight(got.collision, want)
        penalized = want["cost"] + PENALTY * (got.collision + want["violation"])
        np.testing.assert_allclose(got.score, penalized, rtol=1e-7)


def assert_collision_sound_and_tight(collision: np.ndarray, want: dict[str, np.ndarray]) -> None:
    """At least the samples' penetration; positive wherever the dense sampling touches a box, and
    equal to the samples' sum wherever it stays clear by :data:`CLEAR_ENOUGH`."""
    assert np.all(collision >= want["collision"] - 1e-9)
    assert np.all(collision[want["clearance"] <= 0.0] > 0.0)
    clear = want["clearance"] > CLEAR_ENOUGH
    np.testing.assert_allclose(collision[clear], want["collision"][clear], rtol=1e-7, atol=1e-9)


def test_a_pass_between_samples_is_a_collision():
    """Candidates whose samples all lie outside a box that the path crosses between two of them
    (the test the kernel had before found them clear) collide; near misses that stay clear do not."""
    env = primer_env.parallel_env(scenario="single_trefoil", perception="oracle")
    obs, _ = env.reset(seed=3)
    agent_obs = obs["drone_0"]
    rng = np.random.default_rng(0)
    actions = np.clip(rng.normal(0.0, 0.5, (400, 22)), -1.0, 1.0)
    actions[:, :15] = np.tile(agent_obs["obstacles"][0, :3], 5) + rng.normal(0.0, 0.08, (400, 15))
    actions[:, 21] = rng.uniform(-1.0, -0.6, 400)  # short and fast: wide gaps between samples
    actions = np.clip(actions, -1.0, 1.0)
    got = evaluate(agent_obs, actions, CFG)
    want = reference(agent_obs, actions, CFG)
    between = (want["collision"] == 0.0) & (want["clearance"] <= 0.0)
    near_miss = (want["clearance"] > CLEAR_ENOUGH) & (want["clearance"] < 0.3)
    assert between.sum() >= 3 and near_miss.sum() >= 3  # the scene exercises both cases
    assert np.all(got.collision[between] > 0.0)
    assert np.all(got.collision[near_miss] == 0.0)
    assert_collision_sound_and_tight(got.collision, want)


def test_only_the_obstacles_get_the_prediction_margin():
    """The agents' trajectories are shared exactly: their boxes grow by the margin only."""
    env = primer_env.parallel_env(scenario="random", num_drones=3, num_obstacles=3, perception="oracle")
    obs, _ = env.reset(seed=11)
    scene = scene_from_observation(obs["drone_0"])
    k, n = scene.shape
    assert k > 0 and n > 0
    plain = inflated_half_sizes(scene, ExpertConfig(prediction_margin=0.0))
    grown = inflated_half_sizes(scene, ExpertConfig(prediction_margin=0.3))
    np.testing.assert_allclose(plain[:k], scene.obstacle_size / 2 + 0.1 + 0.15)
    np.testing.assert_allclose(grown[:k] - plain[:k], 0.3)
    np.testing.assert_array_equal(grown[k:], plain[k:])


def test_the_reference_is_not_trivially_satisfied():
    """The scenes above exercise every term: FOV, collisions and limit excess all occur."""
    env = primer_env.parallel_env(scenario="random", num_drones=3, num_obstacles=3, perception="oracle")
    obs, _ = env.reset(seed=11)
    agent_obs = obs["drone_0"]
    rng = np.random.default_rng(5)
    actions = np.clip(rng.normal(0.0, 0.4, (8, 22)), -1.0, 1.0)
    actions[0, :15] = np.tile(agent_obs["obstacles"][0, :3], 5)
    actions[1, 21] = -1.0  # the shortest time: over the limits
    scores = evaluate(agent_obs, actions, CFG)
    assert scores.collision[0] > 0 and scores.violation[1] > 0
    assert len(scene_from_observation(agent_obs).obstacle_ctrl) > 0
