import numpy as np
import pytest
import torch

from primer_il.policy import PolicyConfig, StudentPolicy, batch_observations

SMALL = PolicyConfig(num_candidates=3, lstm_hidden=8, mlp_hidden=32, mlp_layers=2)


def _obs(n_obst, n_agents, slots_o=4, slots_a=4, seed=0):
    rng = np.random.default_rng(seed)
    obs = {"own": rng.uniform(-1, 1, 11).astype(np.float32)}
    for key, n, slots in (("obstacles", n_obst, slots_o), ("agents", n_agents, slots_a)):
        arr = np.zeros((slots, 33), np.float32)
        arr[:n] = rng.uniform(-0.3, 0.3, (n, 33))
        obs[key] = arr
        obs[f"{key}_mask"] = (np.arange(slots) < n).astype(np.float32)
    return obs


@pytest.mark.parametrize("n_obst", [0, 1, 4])
@pytest.mark.parametrize("n_agents", [0, 2, 4])
def test_accepts_any_count_up_to_the_slots(n_obst, n_agents):
    torch.manual_seed(0)
    policy = StudentPolicy(SMALL)
    out = policy(batch_observations([_obs(n_obst, n_agents)]))
    assert out.shape == (1, 3, 22)
    assert torch.all(out.abs() <= 1.0)


def test_padding_does_not_change_the_output():
    torch.manual_seed(0)
    policy = StudentPolicy(SMALL)
    few = _obs(2, 1, slots_o=2, slots_a=1)
    many = _obs(2, 1, slots_o=6, slots_a=5)  # same filled slots (same seed), more padding
    a, b = policy(batch_observations([few])), policy(batch_observations([many]))
    torch.testing.assert_close(a, b)


def test_empty_slot_sets_and_zero_slots_agree():
    torch.manual_seed(0)
    policy = StudentPolicy(SMALL)
    none = _obs(0, 0, slots_o=0, slots_a=0)
    padded = _obs(0, 0)
    torch.testing.assert_close(policy(batch_observations([none])), policy(batch_observations([padded])))


def test_the_obstacles_matter_and_batches_are_independent():
    torch.manual_seed(0)
    policy = StudentPolicy(SMALL)
    obs = [_obs(1, 0, seed=1), _obs(3, 2, seed=2), _obs(0, 1, seed=3)]
    batched = policy(batch_observations(obs))
    for i, o in enumerate(obs):
        torch.testing.assert_close(batched[i : i + 1], policy(batch_observations([o])))
    assert not torch.allclose(batched[0], batched[1])


def test_default_architecture_is_the_papers():
    policy = StudentPolicy()
    linears = [m for m in policy.mlp if isinstance(m, torch.nn.Linear)]
    assert [m.out_features for m in linears] == [1024] * 4 + [6 * 22]
    assert linears[0].in_features == 11 + 2 * 64


@pytest.mark.parametrize("field", ["num_candidates", "lstm_hidden", "mlp_hidden", "mlp_layers"])
def test_bad_config(field):
    with pytest.raises(ValueError, match=f"policy.{field}"):
        PolicyConfig(**{field: 0})
