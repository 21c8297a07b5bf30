"""The observation wrappers: flat ``Box`` and variable-size ``Sequence`` views of the swarm."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium import spaces
from pettingzoo.test import parallel_api_test

import primer_env
from primer_env.env import UAVSwarmEnv
from primer_env.observation import OBS_KEYS, OWN_DIM, SLOT_DIM
from primer_env.wrappers.flatten import FlattenObservation
from primer_env.wrappers.sequence import SequenceObservation

ENV_KW = {"num_drones": 3, "num_obstacles": 2, "max_time": 2.0, "terminate_on_collision": False}


def _make(**overrides) -> UAVSwarmEnv:
    return primer_env.parallel_env(**{**ENV_KW, **overrides})


def _lockstep(wrapped, raw: UAVSwarmEnv, steps: int, seed: int = 0):
    """Yield (wrapped obs, raw obs) of two same-seeded copies driven by the same random actions."""
    rng = np.random.default_rng(seed)
    yield wrapped.reset(seed=seed)[0], raw.reset(seed=seed)[0]
    for _ in range(steps):
        if not raw.agents:
            return
        actions = {a: rng.uniform(-1, 1, 22).astype(np.float32) for a in raw.agents}
        yield wrapped.step(actions)[0], raw.step(actions)[0]


# -- flatten -----------------------------------------------------------------------------------
def test_flat_space_layout_follows_obs_keys() -> None:
    env = FlattenObservation(_make())
    space = env.observation_space("drone_0")
    assert space is env.observation_space("drone_2")  # one object for every drone and call
    n_obs, n_agents = env.unwrapped.max_obstacles, env.unwrapped.max_agents
    size = OWN_DIM + n_obs * SLOT_DIM + n_obs + n_agents * SLOT_DIM + n_agents
    assert isinstance(space, spaces.Box) and space.shape == (size,) and space.dtype == np.float32
    assert list(env.slices) == list(OBS_KEYS)
    assert env.slices["own"] == slice(0, OWN_DIM)
    # The masks are the only entries bounded below by 0.
    for key in OBS_KEYS:
        expected_low = 0.0 if key.endswith("_mask") else -1.0
        assert np.all(space.low[env.slices[key]] == expected_low), key
    assert np.all(space.high == 1.0)
    assert env.unwrapped is env.env  # the raw env, as parallel_api_test expects


def test_flatten_round_trip_equals_dict_observation() -> None:
    env, raw = FlattenObservation(_make()), _make()
    steps = 0
    for flat_obs, dict_obs in _lockstep(env, raw, steps=25):
        assert flat_obs.keys() == dict_obs.keys()
        for agent, flat in flat_obs.items():
            assert flat.dtype == np.float32
            assert env.observation_space(agent).contains(flat)
            back = env.unflatten(flat)
            assert list(back) == list(OBS_KEYS)
            for key in OBS_KEYS:
                np.testing.assert_array_equal(back[key], dict_obs[agent][key], err_msg=key)
            np.testing.assert_array_equal(env.flatten(dict_obs[agent]), flat)
        steps += 1
    assert steps == 21  # reset + 20 steps of 0.1 s until max_time truncates


def test_unflatten_batches() -> None:
    env = FlattenObservation(_make())
    obs, _ = env.reset(seed=1)
    batch = np.stack([obs[a] for a in env.possible_agents])
    back = env.unflatten(batch)
    assert back["obstacles"].shape == (3, env.unwrapped.max_obstacles, SLOT_DIM)
    for i, agent in enumerate(env.possible_agents):
        np.testing.assert_array_equal(back["own"][i], env.unflatten(obs[agent])["own"])


def test_flatten_bad_input() -> None:
    env = FlattenObservation(_make())
    obs, _ = env.reset(seed=0)
    good = env.unflatten(obs["drone_0"])
    with pytest.raises(ValueError, match="agents_mask"):
        env.flatten({k: v for k, v in good.items() if k != "agents_mask"})
    with pytest.raises(ValueError, match=r"obs\['own'\] must have shape \(11,\)"):
        env.flatten({**good, "own": np.zeros(10)})
    with pytest.raises(ValueError, match="dict"):
        env.flatten(obs["drone_0"])
    with pytest.raises(ValueError, match=r"\(\.\.\., 283\)"):
        env.unflatten(np.zeros(282))
    with pytest.raises(ValueError, match="drone_7"):
        env.observation_space("drone_7")
    with pytest.raises(ValueError, match="ParallelEnv"):
        FlattenObservation(primer_env.env())  # the AEC form
    with pytest.raises(ValueError, match="Dict"):
        FlattenObservation(env)  # already flat


# -- sequence ----------------------------------------------------------------------------------
@pytest.mark.parametrize("stack", [False, True])
def test_sequence_lengths_equal_mask_sums(stack: bool) -> None:
    env, raw = SequenceObservation(_make(), stack=stack), _make()
    space = env.observation_space("drone_1")
    assert space is env.observation_space("drone_0")
    assert isinstance(space["obstacles"], spaces.Sequence) and space["obstacles"].stack is stack
    assert space["agents"].feature_space.shape == (SLOT_DIM,)
    lengths = set()
    for seq_obs, dict_obs in _lockstep(env, raw, steps=20, seed=3):
        for agent, obs in seq_obs.items():
            assert space.contains(obs), agent
            assert set(obs) == {"own", "obstacles", "agents"}
            np.testing.assert_array_equal(obs["own"], dict_obs[agent]["own"])
            for key in ("obstacles", "agents"):
                mask = dict_obs[agent][f"{key}_mask"]
                assert len(obs[key]) == int(mask.sum())
                lengths.add((key, len(obs[key])))
                rows = np.asarray(obs[key]).reshape(-1, SLOT_DIM)
                # The filled slots, in the padded order (nearest first).
                np.testing.assert_array_equal(rows, dict_obs[agent][key][: len(rows)])
                assert isinstance(obs[key], np.ndarray if stack else tuple)
    # Both sets are non-empty at some point (otherwise the test shows nothing).
    assert any(n > 0 for key, n in lengths if key == "obstacles")
    assert any(n > 0 for key, n in lengths if key == "agents")


@pytest.mark.parametrize("stack", [False, True])
def test_sequence_of_an_empty_observation(stack: bool) -> None:
    env = SequenceObservation(_make(), stack=stack)
    m_obs, m_ag = env.unwrapped.max_obstacles, env.unwrapped.max_agents
    empty = {
        "own": np.zeros(OWN_DIM, np.float32),
        "obstacles": np.zeros((m_obs, SLOT_DIM), np.float32),
        "obstacles_mask": np.zeros(m_obs, np.float32),
        "agents": np.full((m_ag, SLOT_DIM), 0.5, np.float32),
        "agents_mask": np.r_[1.0, np.zeros(m_ag - 1)].astype(np.float32),
    }
    out = env.to_sequences(empty)
    assert len(out["obstacles"]) == 0 and len(out["agents"]) == 1
    if stack:
        assert out["obstacles"].shape == (0, SLOT_DIM)
    assert env.observation_space("drone_0").contains(out)


def test_sequence_bad_input() -> None:
    env = SequenceObservation(_make())
    raw_obs = _make().reset(seed=0)[0]["drone_0"]
    with pytest.raises(ValueError, match="obstacles_mask"):
        env.to_sequences({k: v for k, v in raw_obs.items() if k != "obstacles_mask"})
    with pytest.raises(ValueError, match="agents"):
        env.to_sequences({**raw_obs, "agents": np.zeros((2, SLOT_DIM))})
    with pytest.raises(ValueError, match="drone_3"):
        env.observation_space("drone_3")
    with pytest.raises(ValueError, match="ParallelEnv"):
        SequenceObservation(object())
    with pytest.raises(ValueError, match="Dict"):
        SequenceObservation(FlattenObservation(_make()))


# -- both --------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "wrap",
    [FlattenObservation, SequenceObservation, lambda e: SequenceObservation(e, stack=True)],
    ids=["flatten", "sequence", "sequence-stacked"],
)
def test_parallel_api(wrap) -> None:
    env = wrap(_make(max_time=3.0))
    parallel_api_test(env, num_cycles=100)
    # Rewards, dones and infos pass through untouched.
    raw = _make(max_time=3.0)
    env.reset(seed=5), raw.reset(seed=5)
    actions = {a: np.zeros(22, np.float32) for a in raw.agents}
    assert env.step(actions)[1:] == raw.step(actions)[1:]
