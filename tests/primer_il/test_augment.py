import numpy as np
import torch

import primer_env
from experts.config import ExpertConfig
from experts.expert import Expert
from primer_env.baseline import straight_to_goal
from primer_il.augment import mirror
from primer_il.policy import OBS_KEYS, batch_observations


def test_the_mirrored_label_is_the_experts_answer_to_the_mirrored_scene():
    env = primer_env.parallel_env(scenario="random", num_drones=2, num_obstacles=2)
    obs, _ = env.reset(seed=5)
    for _ in range(8):  # fly a little so that velocity, acceleration and yaw rate are non-zero
        obs, *_ = env.step({a: straight_to_goal(obs[a]) for a in env.agents})
    o = obs["drone_0"]
    expert = Expert(ExpertConfig(variant="parm_star", num_trajs=1, tol=1e-8))
    label = expert.solve(o)
    assert label.ok
    batch = batch_observations([o])
    batch["expert_actions"] = torch.from_numpy(label.actions[None].astype(np.float32))
    flipped = mirror(batch, torch.tensor([True]))
    assert abs(float(batch["own"][0, 1])) > 1e-4  # a non-trivial reflection
    mirrored_obs = {k: flipped[k][0].numpy() for k in OBS_KEYS}
    answer = expert.solve(mirrored_obs)
    assert answer.ok
    np.testing.assert_allclose(answer.actions[0], flipped["expert_actions"][0, 0].numpy(), atol=2e-3)
    assert np.isclose(answer.costs[0], label.costs[0], rtol=1e-3)


def test_unflipped_samples_pass_through():
    shapes = {"own": (11,), "obstacles": (4, 33), "agents": (2, 33), "expert_actions": (1, 22)}
    batch = {k: torch.randn(3, *s) for k, s in shapes.items()}
    out = mirror(batch, torch.tensor([False, True, False]))
    for key, val in batch.items():
        torch.testing.assert_close(out[key][[0, 2]], val[[0, 2]])
        assert not torch.allclose(out[key][1], val[1])
    twice = mirror(out, torch.tensor([False, True, False]))
    for key, val in batch.items():
        torch.testing.assert_close(twice[key], val)
