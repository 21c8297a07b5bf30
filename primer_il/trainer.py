"""Supervised fitting of the student on the aggregated dataset (one call per DAgger round)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch

from primer_il.augment import mirror
from primer_il.loss import hungarian_loss
from primer_il.policy import OBS_KEYS, StudentPolicy


def labeled_tensors(data: dict[str, np.ndarray]) -> dict[str, torch.Tensor]:
    """The samples that have at least one valid expert solution, as tensors."""
    keep = data["expert_mask"].max(axis=1) > 0.5
    keys = (*OBS_KEYS, "expert_actions", "expert_mask")
    return {k: torch.from_numpy(np.ascontiguousarray(data[k][keep], dtype=np.float32)) for k in keys}


def fit(
    policy: StudentPolicy,
    optimizer: torch.optim.Optimizer,
    data: dict[str, torch.Tensor],
    epochs: int,
    batch_size: int,
    alpha: float,
    rng: np.random.Generator,
    log: Callable[[dict[str, float]], None] | None = None,
    mirror_prob: float = 0.0,
    lr_at: Callable[[float], float] | None = None,
    pos_weight: float = 1.0,
) -> dict[str, float]:
    """``epochs`` passes over ``data`` (from :func:`labeled_tensors`) in shuffled mini-batches.

    With ``mirror_prob > 0`` each sample of a batch is reflected (:mod:`primer_il.augment`) with
    that probability.

    ``alpha`` and ``pos_weight`` weigh the yaw and position terms (:func:`primer_il.loss.hungarian_loss`).
    ``lr_at(progress)`` (if given) sets the learning rate before each step from the fraction of
    this call's steps already taken. ``log`` receives the batch's loss terms after every optimizer
    step. Returns the mean loss terms of the last epoch.
    """
    num = len(data["own"])
    if num == 0:
        raise ValueError("no labeled samples to train on (every expert label failed)")
    policy.train()
    device = next(policy.parameters()).device
    last: dict[str, list[float]] = {}
    steps_per_epoch = -(-num // batch_size)
    step, total_steps = 0, epochs * steps_per_epoch
    for _ in range(epochs):
        last = {"loss": [], "loss_pos": [], "loss_yaw": [], "loss_time": []}
        order = torch.from_numpy(rng.permutation(num))
        for start in range(0, num, batch_size):
            idx = order[start : start + batch_size]
            batch = {k: v[idx] for k, v in data.items()}
            if mirror_prob > 0.0:
                batch = mirror(batch, torch.from_numpy(rng.random(len(idx)) < mirror_prob))
            batch = {k: v.to(device) for k, v in batch.items()}  # the data stay on the CPU
            pred = policy({k: batch[k] for k in OBS_KEYS})
            terms = hungarian_loss(pred, batch["expert_actions"], batch["expert_mask"], alpha, pos_weight)
            if lr_at is not None:
                for group in optimizer.param_groups:
                    group["lr"] = lr_at(step / total_steps)
            step += 1
            optimizer.zero_grad(set_to_none=True)
            terms.total.backward()
            optimizer.step()
            values = {
                "loss": terms.total.item(),
                "loss_pos": terms.pos.item(),
                "loss_yaw": terms.yaw.item(),
                "loss_time": terms.time.item(),
            }
            for key, val in values.items():
                last[key].append(val)
            if log is not None:
                log(values)
    policy.eval()
    return {k: float(np.mean(v)) for k, v in last.items()}
