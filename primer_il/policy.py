"""The PRIMER student: LSTM feature extractors over the obstacle and agent slots, then an MLP.

    own (11) ─────────────────────────────┐
    obstacles (n_o x 33, mask) ─ LSTM(64) ─┼─ concat (139) ─ 4 x [Linear 1024, ReLU] ─ Linear ─ tanh
    agents    (n_a x 33, mask) ─ LSTM(64) ─┘                                          (K x 22)

The slots of an observation are filled nearest first and padded after (docs/design.md#the-observation), so a
slot set is a prefix of length ``mask.sum()``. Each LSTM runs over all slots and the feature is its
output at the last filled slot (an LSTM is causal, so padding after it does not change that); a
set with no filled slot gives a zero feature. Any number of slots is accepted, from 0 up.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from primer_env.core.trajectory import ACTION_DIM
from primer_env.observation import OBS_KEYS, OWN_DIM, SLOT_DIM

#: Floor of the input standardization's scale: an entry nearly constant in the training data
#: (a box size, the height) must not turn a small change at test time into a huge input.
MIN_STD = 0.05


@dataclass
class PolicyConfig:
    """Shape of the student network.

    Args:
        num_candidates: K, the trajectories proposed per decision (the selection picks one).
        lstm_hidden: hidden size of each slot LSTM.
        mlp_hidden: width of the fully connected layers.
        mlp_layers: number of fully connected hidden layers.
    """

    num_candidates: int = 6
    lstm_hidden: int = 64
    mlp_hidden: int = 1024
    mlp_layers: int = 4

    def __post_init__(self) -> None:
        for name in ("num_candidates", "lstm_hidden", "mlp_hidden", "mlp_layers"):
            val = getattr(self, name)
            if not isinstance(val, int) or isinstance(val, bool) or val < 1:
                raise ValueError(f"policy.{name} must be an integer >= 1, got {val!r}")


class SlotEncoder(nn.Module):
    """An LSTM over a padded slot set, read out at the last filled slot."""

    def __init__(self, hidden: int) -> None:
        super().__init__()
        self.lstm = nn.LSTM(SLOT_DIM, hidden, batch_first=True)
        self.hidden = hidden

    def forward(self, slots: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        batch, num = slots.shape[:2]
        if num == 0 or not bool(mask.any()):  # no filled slot anywhere: the feature is zero
            return slots.new_zeros(batch, self.hidden)
        out, _ = self.lstm(slots)
        count = mask.sum(dim=1).round().long()  # filled slots form a prefix
        last = (count - 1).clamp(min=0)
        feature = out[torch.arange(batch, device=slots.device), last]
        return feature * (count > 0).unsqueeze(1).to(feature.dtype)


class StudentPolicy(nn.Module):
    """Maps a batch of observations to ``(batch, K, 22)`` normalized trajectories in [-1, 1]."""

    def __init__(self, config: PolicyConfig | None = None) -> None:
        super().__init__()
        self.config = cfg = config or PolicyConfig()
        self.obstacles = SlotEncoder(cfg.lstm_hidden)
        self.agents = SlotEncoder(cfg.lstm_hidden)
        layers: list[nn.Module] = []
        width = OWN_DIM + 2 * cfg.lstm_hidden
        for _ in range(cfg.mlp_layers):
            layers += [nn.Linear(width, cfg.mlp_hidden), nn.ReLU()]
            width = cfg.mlp_hidden
        layers.append(nn.Linear(width, cfg.num_candidates * ACTION_DIM))
        self.mlp = nn.Sequential(*layers)
        # Input standardization (set from the training data by `fit_normalization`; identity until
        # then). The encoded observation's entries are small (positions / 25 m), which slows Adam.
        self.register_buffer("own_mean", torch.zeros(OWN_DIM))
        self.register_buffer("own_std", torch.ones(OWN_DIM))
        self.register_buffer("slot_mean", torch.zeros(SLOT_DIM))
        self.register_buffer("slot_std", torch.ones(SLOT_DIM))

    @torch.no_grad()
    def fit_normalization(self, own: torch.Tensor, slots: torch.Tensor, mask: torch.Tensor) -> None:
        """Standardize inputs with the statistics of ``own (N, 11)`` and the filled ``slots``."""
        self.own_mean.copy_(own.mean(0))
        self.own_std.copy_(own.std(0).clamp(min=MIN_STD))
        filled = slots[mask > 0.5]
        if len(filled) > 1:
            self.slot_mean.copy_(filled.mean(0))
            self.slot_std.copy_(filled.std(0).clamp(min=MIN_STD))

    def forward(self, obs: dict[str, torch.Tensor]) -> torch.Tensor:
        own = (obs["own"] - self.own_mean) / self.own_std
        obstacles = (obs["obstacles"] - self.slot_mean) / self.slot_std
        agents = (obs["agents"] - self.slot_mean) / self.slot_std
        features = torch.cat(
            [own, self.obstacles(obstacles, obs["obstacles_mask"]), self.agents(agents, obs["agents_mask"])],
            dim=1,
        )
        out = torch.tanh(self.mlp(features))
        return out.view(-1, self.config.num_candidates, ACTION_DIM)


def batch_observations(observations: list[dict[str, np.ndarray]]) -> dict[str, torch.Tensor]:
    """Stack env observations (one dict per drone) into float32 tensors with a batch axis.

    Slot sets of different lengths are zero-padded to the longest (with mask 0).
    """
    if not observations:
        raise ValueError("observations must hold at least one observation")
    out = {}
    for key in OBS_KEYS:
        arrays = [np.asarray(o[key], dtype=np.float32) for o in observations]
        if len(arrays) == 1:
            out[key] = torch.from_numpy(arrays[0][None])
        else:
            out[key] = torch.from_numpy(np.stack(arrays) if key == "own" else stack_slots(arrays))
    return out


def stack_slots(arrays: list[np.ndarray]) -> np.ndarray:
    """Stack slot sets (or their masks) of different lengths, zero-padded to the longest."""
    width = max(len(a) for a in arrays)
    if all(len(a) == width for a in arrays):
        return np.stack(arrays)
    return np.stack([np.pad(a, [(0, width - len(a))] + [(0, 0)] * (a.ndim - 1)) for a in arrays])
