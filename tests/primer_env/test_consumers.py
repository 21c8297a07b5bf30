"""Third-party consumers of the ParallelEnv: TorchRL, SuperSuit, RLlib and PettingZoo's video recorder.

Each test skips cleanly when its library is absent. Episodes are short (``max_time`` of 0.5-1 s,
i.e. 5-10 steps of 0.1 s) so that the episode boundaries are exercised too.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import primer_env
from primer_env.env import INFO_KEYS
from primer_env.observation import OBS_KEYS, OWN_DIM, SLOT_DIM
from primer_env.wrappers.flatten import FlattenObservation

N_DRONES = 3
# No termination at a collision: the episodes end by truncation at max_time, whatever the random actions do.
ENV_KW = {"num_drones": N_DRONES, "num_obstacles": 2, "terminate_on_collision": False}


# -- TorchRL -----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def torchrl_pz():
    pytest.importorskip("torchrl")
    from torchrl.envs.libs import pettingzoo as torchrl_pz

    return torchrl_pz


def _torchrl_env(torchrl_pz, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "tested with pettingzoo 1.24.3 only"
        return torchrl_pz.PettingZooWrapper(primer_env.parallel_env(**ENV_KW, max_time=1.0), seed=0, **kwargs)


def test_torchrl_specs_and_rollout(torchrl_pz) -> None:
    from torchrl.envs.utils import check_env_specs

    env = _torchrl_env(torchrl_pz)
    assert env.group_map == {"drone": [f"drone_{i}" for i in range(N_DRONES)]}
    check_env_specs(env)
    assert env.full_action_spec["drone", "action"].shape == (N_DRONES, 22)
    td = env.rollout(max_steps=50)  # random actions; stops at the first done
    steps = 10  # max_time 1.0 s / 0.1 s per step
    assert td.batch_size == (steps,)
    obs = td["next", "drone", "observation"]
    assert set(obs.keys()) == set(OBS_KEYS)
    assert obs["own"].shape == (steps, N_DRONES, OWN_DIM)
    assert obs["obstacles"].shape[-1] == SLOT_DIM
    assert td["next", "drone", "reward"].shape == (steps, N_DRONES, 1)
    info = td["next", "drone", "info"]
    assert set(info.keys()) == set(INFO_KEYS)
    for key in INFO_KEYS:
        assert info[key].dtype.is_floating_point and info[key].shape == (steps, N_DRONES), key
    # The info flag mirrors the observation's decision-due entry, and some drone decides at some step.
    assert (info["decision_due"] == obs["own"][..., -1]).all()
    assert info["decision_due"].sum() > 0
    assert np.allclose(info["sim_time"][:, 0].numpy(), 0.1 * np.arange(1, steps + 1), atol=1e-5)
    # All drones end together, by truncation at max_time; nothing is done before.
    done = td["next", "drone", "done"].squeeze(-1)
    assert (done == done[:, :1]).all()
    assert done[-1].all() and not done[:-1].any()
    assert td["next", "done"].squeeze(-1).tolist() == [False] * (steps - 1) + [True]
    assert td["next", "truncated"][-1].item() and not td["next", "terminated"].any()


def test_torchrl_auto_reset_and_mask(torchrl_pz) -> None:
    # done_on_any (TorchRL's parallel default) and all() agree because every drone ends together.
    env = _torchrl_env(torchrl_pz, use_mask=True, done_on_any=False)
    td = env.rollout(max_steps=25, break_when_any_done=False)
    done = td["next", "done"].squeeze(-1)
    assert done.nonzero().flatten().tolist() == [9, 19]
    sim_time = td["next", "drone", "info", "sim_time"][:, 0]
    assert sim_time[10].item() == pytest.approx(0.1)  # a fresh episode after the reset
    # Every drone stays alive until the episode ends, then all leave at once.
    mask = td["next", "drone", "mask"]
    assert mask[~done].all() and not mask[done].any()


# -- SuperSuit ---------------------------------------------------------------------------------
@pytest.mark.parametrize("flat", [True, False], ids=["flattened", "dict"])
def test_supersuit_vec_env(flat: bool) -> None:
    ss = pytest.importorskip("supersuit")
    par = primer_env.parallel_env(**ENV_KW, max_time=0.5)
    if flat:
        par = FlattenObservation(par)
    venv = ss.pettingzoo_env_to_vec_env_v1(par)
    assert venv.num_envs == N_DRONES
    obs, infos = venv.reset(seed=0)
    if flat:
        assert obs.shape == (N_DRONES, *par.observation_space("drone_0").shape)
    else:
        assert obs["own"].shape == (N_DRONES, OWN_DIM)
    assert [set(i) for i in infos] == [set(INFO_KEYS)] * N_DRONES
    rng = np.random.default_rng(0)
    ends = []
    for t in range(12):
        obs, rew, term, trunc, infos = venv.step(rng.uniform(-1, 1, (N_DRONES, 22)).astype(np.float32))
        assert rew.shape == (N_DRONES,) and rew.dtype == np.float32
        assert not term.any()
        assert trunc.all() or not trunc.any()  # the fixed agent set ends together
        if trunc.all():
            ends.append(t)
            assert all("terminal_observation" in i for i in infos)
        # MarkovVectorEnv asserts par_env.agents == possible_agents after each step (no death).
        assert par.agents == par.possible_agents
    assert ends == [4, 9]  # 5 steps per episode, then SuperSuit resets


def test_supersuit_concat_vec_envs() -> None:
    ss = pytest.importorskip("supersuit")
    par = FlattenObservation(primer_env.parallel_env(**ENV_KW, max_time=0.5))
    venv = ss.concat_vec_envs_v1(ss.pettingzoo_env_to_vec_env_v1(par), 2, num_cpus=0, base_class="gymnasium")
    assert venv.num_envs == 2 * N_DRONES
    obs, _ = venv.reset(seed=0)
    assert obs.shape == (2 * N_DRONES, 283)
    obs, rew, term, trunc, _ = venv.step(np.zeros((2 * N_DRONES, 22), np.float32))
    assert obs.shape == (2 * N_DRONES, 283) and rew.shape == (2 * N_DRONES,)
    assert not term.any() and not trunc.any()


# -- RLlib -------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def rllib_pz():
    pytest.importorskip("ray.rllib")
    from ray.rllib.env.wrappers import pettingzoo_env as rllib_pz

    return rllib_pz


def test_rllib_parallel_pettingzoo_env(rllib_pz) -> None:
    import ray
    from ray.rllib.utils.pre_checks.env import check_multiagent_environments

    env = rllib_pz.ParallelPettingZooEnv(primer_env.parallel_env(**ENV_KW, max_time=0.5))
    agents = {f"drone_{i}" for i in range(N_DRONES)}
    assert set(env.possible_agents) == agents
    assert set(env.observation_space.keys()) == agents and set(env.action_space.keys()) == agents
    check_multiagent_environments(env)
    obs, infos = env.reset(seed=0)
    assert set(obs) == set(infos) == agents
    rng = np.random.default_rng(0)
    steps = 0
    for _ in range(10):
        steps += 1
        actions = {a: rng.uniform(-1, 1, 22).astype(np.float32) for a in obs}
        obs, rew, terms, truncs, infos = env.step(actions)
        assert set(obs) == set(rew) == set(infos) == agents
        assert set(terms) == set(truncs) == agents | {"__all__"}
        for a in agents:
            assert env.observation_space[a].contains(obs[a])
            assert isinstance(rew[a], float) and set(infos[a]) == set(INFO_KEYS)
        assert not terms["__all__"]
        # "__all__" is all() over the drones; they end together, so it equals each drone's flag.
        assert all(truncs[a] == truncs["__all__"] for a in agents)
        if truncs["__all__"]:
            break
    assert steps == 5  # of 0.1 s: max_time
    assert not ray.is_initialized()  # no cluster was needed


@pytest.mark.xfail(raises=TypeError, strict=True, reason="RLlib passes a mode to ParallelEnv.render()")
def test_rllib_render_passes_a_mode(rllib_pz) -> None:
    # ParallelPettingZooEnv.render() calls par_env.render(self.render_mode), while PettingZoo's
    # ParallelEnv.render() takes no argument. Render the wrapped env instead: env.par_env.render().
    env = rllib_pz.ParallelPettingZooEnv(primer_env.parallel_env(**ENV_KW, render_mode="rgb_array"))
    env.render()


# -- PettingZoo RecordVideoParallel ------------------------------------------------------------
def test_record_video_parallel(tmp_path) -> None:
    pytest.importorskip("moviepy")
    from pettingzoo.utils.wrappers import RecordVideoParallel

    raw = primer_env.parallel_env(render_mode="rgb_array", num_drones=2, num_obstacles=1, max_time=0.5)
    folder = tmp_path / "videos"  # a new folder: RecordVideoParallel warns when it overwrites one
    env = RecordVideoParallel(
        raw, video_folder=str(folder), episode_trigger=lambda ep: ep == 0, name_prefix="uav"
    )
    assert env.frames_per_sec == 10  # from metadata["render_fps"] = 1 / decision_dt
    env.reset(seed=0)
    steps = 0
    while env.agents:
        env.step({a: np.zeros(22, np.float32) for a in env.agents})
        steps += 1
    env.close()  # writes the video
    video = folder / "uav-episode-0.mp4"
    assert video.is_file() and video.stat().st_size > 1000
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    frames, _ = imageio_ffmpeg.count_frames_and_secs(str(video))
    assert frames == steps + 1  # the reset frame and one per step
