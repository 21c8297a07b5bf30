import numpy as np
import pytest
import torch

from primer_env.observation import OWN_DIM, SLOT_DIM
from primer_il.augment import mirrored_observation, reflected_actions
from primer_il.inference import InferencePolicy
from primer_il.policy import StudentPolicy, batch_observations


def observation(rng: np.random.Generator, obstacles: int, agents: int, slots: int = 4) -> dict:
    def group(filled: int) -> tuple[np.ndarray, np.ndarray]:
        arr = np.zeros((slots, SLOT_DIM), np.float32)
        arr[:filled] = rng.uniform(-0.5, 0.5, (filled, SLOT_DIM))
        return arr, (np.arange(slots) < filled).astype(np.float32)

    obs_slots, obs_mask = group(obstacles)
    agent_slots, agent_mask = group(agents)
    return {
        "own": rng.uniform(-0.5, 0.5, OWN_DIM).astype(np.float32),
        "obstacles": obs_slots,
        "obstacles_mask": obs_mask,
        "agents": agent_slots,
        "agents_mask": agent_mask,
    }


@pytest.fixture(scope="module")
def policy() -> StudentPolicy:
    torch.manual_seed(0)
    policy = StudentPolicy()
    # Non-trivial input statistics, so the copy must apply the standardization like the original.
    policy.own_mean.uniform_(-0.1, 0.1)
    policy.slot_std.uniform_(0.5, 2.0)
    return policy.eval()


def eager(policy: StudentPolicy, observations: list[dict]) -> np.ndarray:
    with torch.inference_mode():
        return policy(batch_observations(observations)).double().numpy()


@pytest.mark.parametrize(("obstacles", "agents"), [(0, 0), (1, 0), (0, 3), (2, 4), (4, 4)])
def test_fp32_single_observation_equals_the_policy(policy, obstacles, agents):
    obs = observation(np.random.default_rng(obstacles * 10 + agents), obstacles, agents)
    got = InferencePolicy(policy, "fp32")([obs])
    np.testing.assert_allclose(got, eager(policy, [obs]), atol=2e-6)


def test_fp32_batch_equals_the_policy_and_int8_stays_close(policy):
    rng = np.random.default_rng(1)
    batch = [observation(rng, int(rng.integers(0, 5)), int(rng.integers(0, 5))) for _ in range(16)]
    want = eager(policy, batch)
    np.testing.assert_allclose(InferencePolicy(policy, "fp32")(batch), want, atol=2e-6)
    np.testing.assert_allclose(InferencePolicy(policy, "fp32").batched(batch), want, atol=2e-6)
    int8 = InferencePolicy(policy, "int8")
    err = np.abs(int8(batch) - want)
    assert err.max() < 0.05 and err.max() > 0.0  # quantized: close, but not the same weights
    # torch's batched int8 forward sets one activation scale for the batch: close, not equal.
    np.testing.assert_allclose(int8.batched(batch), int8(batch), atol=0.01)


@pytest.mark.parametrize("precision", ["fp32", "int8"])
@pytest.mark.parametrize("mirror", [False, True])
def test_candidates_do_not_depend_on_the_rest_of_the_batch(policy, precision, mirror):
    """A drone computes alone on board: what the others replanning in the same step see must not
    reach its candidates."""
    rng = np.random.default_rng(5)
    batch = [observation(rng, int(rng.integers(0, 5)), int(rng.integers(0, 5))) for _ in range(5)]
    net = InferencePolicy(policy, precision, mirror=mirror)
    together = net(batch)
    for i, obs in enumerate(batch):
        np.testing.assert_array_equal(together[i], net([obs])[0])


def test_int8_batched_forward_depends_on_the_batch(policy):
    """The coupling the per-observation forward removes (so the test above can fail): one
    observation's candidates from torch's batched int8 forward change with its batch mates."""
    rng = np.random.default_rng(5)
    batch = [observation(rng, int(rng.integers(0, 5)), int(rng.integers(0, 5))) for _ in range(5)]
    net = InferencePolicy(policy, "int8")
    assert not np.array_equal(net.batched(batch)[0], net.batched(batch[:1])[0])


def test_int8_mirror_keeps_each_drones_rows_together(policy):
    rng = np.random.default_rng(6)
    batch = [observation(rng, 2, int(rng.integers(0, 3))) for _ in range(3)]
    int8 = InferencePolicy(policy, "int8", mirror=True)(batch)
    fp32 = InferencePolicy(policy, "fp32", mirror=True)(batch)
    assert int8.shape == fp32.shape == (3, 2 * policy.config.num_candidates, 22)
    np.testing.assert_allclose(int8, fp32, atol=0.05)  # a mix-up of drones would be far off


def test_an_empty_batch_is_an_error(policy):
    with pytest.raises(ValueError, match="at least one observation"):
        InferencePolicy(policy, "fp32")([])
    with pytest.raises(ValueError, match="at least one observation"):
        InferencePolicy(policy, "int8").batched([])


def test_the_copy_does_not_follow_later_training(policy):
    obs = observation(np.random.default_rng(2), 2, 1)
    frozen = InferencePolicy(policy, "fp32")
    before = frozen([obs])
    changed = StudentPolicy()
    changed.load_state_dict(policy.state_dict())
    with torch.no_grad():
        changed.mlp[0].bias.add_(1.0)
    np.testing.assert_array_equal(frozen([obs]), before)
    assert not np.allclose(InferencePolicy(changed, "fp32")([obs]), before)


def test_bad_precision_is_named(policy):
    with pytest.raises(ValueError, match="precision must be one of"):
        InferencePolicy(policy, "fp16")


@pytest.mark.parametrize("count", [1, 3])
def test_mirror_adds_the_reflected_observations_candidates_reflected_back(policy, count):
    rng = np.random.default_rng(3)
    batch = [observation(rng, 2, 1) for _ in range(count)]
    got = InferencePolicy(policy, "fp32", mirror=True)(batch)
    assert got.shape == (count, 2 * policy.config.num_candidates, 22)
    k = policy.config.num_candidates
    np.testing.assert_allclose(got[:, :k], eager(policy, batch), atol=2e-6)
    want = reflected_actions(eager(policy, [mirrored_observation(o) for o in batch]))
    np.testing.assert_allclose(got[:, k:], want, atol=2e-6)
    assert np.abs(got[:, k:] - got[:, :k]).max() > 1e-3  # an untrained network is not symmetric


def test_the_reflection_negates_y_and_yaw_and_is_its_own_inverse():
    obs = observation(np.random.default_rng(4), 1, 1)
    flipped = mirrored_observation(obs)
    assert flipped["own"][1] == -obs["own"][1] and flipped["own"][6] == -obs["own"][6]  # v_y, yaw rate
    assert flipped["own"][0] == obs["own"][0] and flipped["own"][9] == obs["own"][9]  # v_x, goal z
    assert flipped["obstacles"][0, 4] == -obs["obstacles"][0, 4]  # the second control point's y
    np.testing.assert_array_equal(flipped["obstacles_mask"], obs["obstacles_mask"])
    twice = mirrored_observation(flipped)
    for key in obs:
        np.testing.assert_array_equal(twice[key], obs[key])
    action = np.linspace(-1.0, 1.0, 22)
    back = reflected_actions(action)
    assert back[1] == -action[1] and back[0] == action[0] and back[15] == -action[15]
    assert back[21] == action[21]  # the time
    np.testing.assert_array_equal(reflected_actions(back), action)


def test_bad_mirror_is_named(policy):
    with pytest.raises(ValueError, match="mirror must be true or false"):
        InferencePolicy(policy, "fp32", mirror="yes")
