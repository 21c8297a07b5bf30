"""The imitation loss: Hungarian matching of the K student candidates to the expert's solutions.

For each sample, the student proposes K trajectories and the expert gives up to K valid ones
(``mask``). The valid expert trajectories are matched one-to-one to student candidates by the
Hungarian algorithm on the position error; on the matched pairs

    loss = pos_weight * L_pos + alpha * L_yaw + L_time

where each term is the mean squared error of that part of the 22-number action (position
``[0:15]``, yaw ``[15:21]``, time ``[21]``), averaged over matched pairs. Yaw entries are scaled by
10 pi and so are small: ``alpha`` (70, as the paper describes, and applied here) restores their
weight. ``pos_weight = 1`` is the paper's loss. Positions are scaled by 25 m and are just as small,
and the original code, which never applied alpha, weighed the two alike; with alpha applied and
``pos_weight = 1`` position gets 1/70 of yaw's weight (``dagger.pos_weight`` raises it; its
measured effect is in :class:`primer_il.dagger.DaggerConfig`). Unmatched candidates
get no gradient; samples with no valid expert solution are masked out.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch
from scipy.optimize import linear_sum_assignment

POS, YAW, TIME = slice(0, 15), slice(15, 21), slice(21, 22)


class LossTerms(NamedTuple):
    total: torch.Tensor
    pos: torch.Tensor
    yaw: torch.Tensor
    time: torch.Tensor
    matched: int


def match(pred: torch.Tensor, expert: torch.Tensor, mask: torch.Tensor) -> tuple[np.ndarray, np.ndarray]:
    """Indices ``(sample, student, expert)`` of the matched pairs, as two flat index arrays.

    Returns ``(rows, cols)`` where ``rows[:, 0]`` is the sample, ``rows[:, 1]`` the student
    candidate and ``cols`` the expert solution.
    """
    with torch.no_grad():
        cost = ((pred[:, :, None, POS] - expert[:, None, :, POS]) ** 2).mean(-1).cpu().numpy()
    valid = mask.cpu().numpy() > 0.5
    rows, cols = [], []
    for b in np.nonzero(valid.any(axis=1))[0]:
        keep = np.nonzero(valid[b])[0]
        student, chosen = linear_sum_assignment(cost[b][:, keep])
        rows.append(np.stack([np.full(len(student), b), student], axis=1))
        cols.append(keep[chosen])
    if not rows:
        return np.zeros((0, 2), dtype=np.int64), np.zeros(0, dtype=np.int64)
    return np.concatenate(rows), np.concatenate(cols)


def hungarian_loss(
    pred: torch.Tensor,
    expert: torch.Tensor,
    mask: torch.Tensor,
    alpha: float = 70.0,
    pos_weight: float = 1.0,
) -> LossTerms:
    """The loss of the module docstring.

    Args:
        pred: student output ``(B, K, 22)``.
        expert: expert solutions ``(B, J, 22)`` (padding rows arbitrary), ``J <= K``.
        mask: ``(B, J)``, 1 for a valid expert solution.
        alpha: weight of the yaw term (>= 0).
        pos_weight: weight of the position term (>= 0).
    """
    if alpha < 0:
        raise ValueError(f"alpha must be >= 0, got {alpha}")
    if pos_weight < 0:
        raise ValueError(f"pos_weight must be >= 0, got {pos_weight}")
    if pred.ndim != 3 or expert.ndim != 3 or pred.shape[-1] != expert.shape[-1]:
        raise ValueError(
            f"pred and expert must be (B, K, 22) and (B, J, 22), got {pred.shape}, {expert.shape}"
        )
    if expert.shape[1] > pred.shape[1]:
        raise ValueError(f"more expert solutions ({expert.shape[1]}) than candidates ({pred.shape[1]})")
    rows, cols = match(pred, expert, mask)
    if len(cols) == 0:
        zero = pred.sum() * 0.0  # keeps the graph (and the device) for backward
        return LossTerms(zero, zero, zero, zero, 0)
    rows_t = torch.as_tensor(rows, device=pred.device)
    cols_t = torch.as_tensor(cols, device=pred.device)
    diff = pred[rows_t[:, 0], rows_t[:, 1]] - expert[rows_t[:, 0], cols_t]
    pos = (diff[:, POS] ** 2).mean()
    yaw = (diff[:, YAW] ** 2).mean()
    time = (diff[:, TIME] ** 2).mean()
    return LossTerms(pos_weight * pos + alpha * yaw + time, pos, yaw, time, len(cols))
