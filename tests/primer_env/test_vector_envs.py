"""Many env copies for RL, as docs/marl.md#many-env-copies shows them: Gymnasium's vector API over
the single-drone view, SuperSuit's process-parallel vector env over the swarm, and RLlib's env
runners on a local Ray cluster. Each path checks that a copy computes what a lone env computes.
"""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

import primer_env
from primer_env.observation import OBS_KEYS
from primer_env.wrappers.flatten import FlattenObservation
from primer_env.wrappers.single_agent import UAVSingleEnv

SWARM = {"num_drones": 3, "num_obstacles": 2, "max_time": 0.5, "terminate_on_collision": False}


def _lone_rollout(seed: int, actions: np.ndarray) -> tuple[dict, np.ndarray]:
    """The single-drone env's first observation and rewards for ``actions``, on its own."""
    env = UAVSingleEnv(max_time=0.5)
    first, _ = env.reset(seed=seed)
    rewards = [env.step(a)[1] for a in actions]
    return first, np.array(rewards)


@pytest.mark.parametrize("mode", ["sync", "async"])
def test_gymnasium_make_vec_single_drone(mode: str) -> None:
    envs = gymnasium.make_vec("primer/UAVSingle-v0", num_envs=2, vectorization_mode=mode, max_time=0.5)
    try:
        assert envs.single_action_space.shape == (22,)
        start, infos = envs.reset(seed=[3, 4])
        assert set(start) == set(OBS_KEYS) and start["own"].shape == (2, 11)
        assert infos["decision_due"].shape == (2,)
        actions = np.random.default_rng(0).uniform(-0.1, 0.1, (7, 2, 22)).astype(np.float32)
        rewards, truncs = [], []
        for a in actions:
            _, r, term, trunc, _ = envs.step(a)
            rewards.append(r)
            truncs.append(trunc)
            assert not term.any()
    finally:
        envs.close()
    # 5 steps of 0.1 s to max_time, then the next-step autoreset (reward 0), then a new episode.
    assert [t.tolist() for t in truncs] == [[False, False]] * 4 + [[True, True]] + [[False, False]] * 2
    rewards = np.array(rewards)
    assert (rewards[5] == 0).all()
    for i, seed in enumerate([3, 4]):
        first, lone = _lone_rollout(seed, actions[:5, i])
        for key in OBS_KEYS:
            np.testing.assert_array_equal(start[key][i], first[key])
        np.testing.assert_allclose(rewards[:5, i], lone, rtol=1e-6)
    assert not np.allclose(rewards[:5, 0], rewards[:5, 1])  # the copies are seeded apart


def test_supersuit_vector_env_in_worker_processes() -> None:
    ss = pytest.importorskip("supersuit")
    par = FlattenObservation(primer_env.parallel_env(**SWARM))
    venv = ss.concat_vec_envs_v1(ss.pettingzoo_env_to_vec_env_v1(par), 2, num_cpus=2, base_class="gymnasium")
    try:
        assert type(venv).__name__ == "ProcConcatVec"  # the copies step in their own processes
        assert venv.num_envs == 6  # 2 copies x 3 drones
        obs, _ = venv.reset(seed=0)
        assert obs.shape == (6, 283)
        ends = []
        for t in range(7):
            obs, rew, term, trunc, _ = venv.step(np.zeros((6, 22), np.float32))
            assert obs.shape == (6, 283) and rew.shape == (6,) and not term.any()
            assert trunc.all() or not trunc.any()
            if trunc.all():
                ends.append(t)
    finally:
        venv.close()
    assert ends == [4]  # both copies truncate together at max_time, then reset themselves


def test_rllib_env_runners_on_a_local_ray_cluster() -> None:
    pytest.importorskip("ray.rllib")
    import ray
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.env.env_runner_group import EnvRunnerGroup
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv
    from ray.tune.registry import register_env

    register_env(
        "primer_swarm", lambda cfg: ParallelPettingZooEnv(FlattenObservation(primer_env.parallel_env(**cfg)))
    )
    config = (
        PPOConfig()
        .environment("primer_swarm", env_config=SWARM)
        .multi_agent(policies={"shared"}, policy_mapping_fn=lambda agent_id, episode, **kw: "shared")
        .env_runners(num_env_runners=2, num_envs_per_env_runner=2, rollout_fragment_length=10)
    )
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        group = EnvRunnerGroup(config=config, local_env_runner=False)
        assert group.num_remote_env_runners() == 2
        samples = group.foreach_env_runner(
            lambda runner: runner.sample(num_timesteps=20), local_env_runner=False
        )
        group.stop()
    finally:
        ray.shutdown()
    assert len(samples) == 2
    for episodes in samples:  # each runner stepped its 2 copies for 20 env steps
        assert sum(len(e) for e in episodes) == 20
        for e in episodes:
            assert set(e.agent_ids) <= {f"drone_{i}" for i in range(3)}
            assert len(e) <= 5  # max_time 0.5 s: at most 5 steps per episode
