import numpy as np
import pytest
import torch

from primer_il.dagger import DaggerConfig
from primer_il.policy import StudentPolicy
from primer_il.trainer import fit


def test_the_cosine_schedule_runs_from_lr_to_lr_min():
    cfg = DaggerConfig(lr=1e-3, lr_schedule="cosine", lr_min=1e-5)
    assert cfg.lr_at(0.0) == pytest.approx(1e-3)
    assert cfg.lr_at(0.5) == pytest.approx(0.5 * (1e-3 + 1e-5))
    assert cfg.lr_at(1.0) == pytest.approx(1e-5)
    assert DaggerConfig(lr=1e-3, lr_schedule="constant").lr_at(0.7) == 1e-3


def test_fit_sets_the_learning_rate_before_every_step():
    torch.manual_seed(0)
    policy = StudentPolicy()
    n = 10
    data = {
        "own": torch.zeros(n, 11), "obstacles": torch.zeros(n, 1, 33), "obstacles_mask": torch.ones(n, 1),
        "agents": torch.zeros(n, 1, 33), "agents_mask": torch.zeros(n, 1),
        "expert_actions": torch.rand(n, 1, 22) * 0.2, "expert_mask": torch.ones(n, 1),
    }  # fmt: skip
    seen = []
    optimizer = torch.optim.Adam(policy.parameters(), lr=1.0)

    def lr_at(progress: float) -> float:
        seen.append(progress)
        return 1e-4 * (1.0 - progress)

    fit(
        policy, optimizer, data, epochs=2, batch_size=4, alpha=70.0, rng=np.random.default_rng(0), lr_at=lr_at
    )
    assert seen == pytest.approx([i / 6 for i in range(6)])  # 2 epochs x 3 batches
    assert optimizer.param_groups[0]["lr"] == pytest.approx(1e-4 * (1 - 5 / 6))
