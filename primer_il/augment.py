"""Mirror augmentation: the planning problem is symmetric under the reflection y -> -y of frame f.

Reflecting a scene about frame f's x-z plane (the drone's heading plane) maps every expert
solution to the solution of the reflected scene: the dynamics, limits and the camera cone are
symmetric, gravity is along z, yaw angles change sign. So each labeled sample gives a second one
for free: negate the y components of velocity, acceleration, goal, the slots' control points and
the trajectory's control points, and negate the yaw rate and the yaw control points.

The same reflection serves in flight (:class:`primer_il.inference.InferencePolicy` with
``mirror``): the network's candidates for the reflected observation, reflected back
(:func:`mirrored_observation`, :func:`reflected_actions`), are candidates for the original one.
"""

from __future__ import annotations

import numpy as np
import torch
from numpy.typing import NDArray

from primer_env.core.trajectory import NUM_FREE_POS, NUM_POS_CTRL


def _sign(size: int, negate: list[int]) -> torch.Tensor:
    sign = torch.ones(size)
    sign[negate] = -1.0
    return sign


#: own = v (3), a (3), yaw rate, goal (3), decision flag.
OWN_SIGN = _sign(11, [1, 4, 6, 8])
#: a slot = 10 control points (x, y, z) then the box size (3).
SLOT_SIGN = _sign(33, [3 * i + 1 for i in range(NUM_POS_CTRL)])
#: an action = 5 free position points (x, y, z), 6 yaw points, the time.
ACTION_SIGN = _sign(22, [3 * i + 1 for i in range(NUM_FREE_POS)] + list(range(15, 21)))


def mirror(batch: dict[str, torch.Tensor], flip: torch.Tensor) -> dict[str, torch.Tensor]:
    """Reflect the samples where ``flip`` (bool, ``(B,)``) is set; other entries pass through."""
    out = dict(batch)
    f = flip.view(-1, 1)
    out["own"] = torch.where(f, batch["own"] * OWN_SIGN, batch["own"])
    for key in ("obstacles", "agents"):
        out[key] = torch.where(f.unsqueeze(-1), batch[key] * SLOT_SIGN, batch[key])
    actions = batch["expert_actions"]
    out["expert_actions"] = torch.where(f.unsqueeze(-1), actions * ACTION_SIGN, actions)
    return out


_OWN = OWN_SIGN.numpy()
_SLOT = SLOT_SIGN.numpy()
_ACTION = ACTION_SIGN.numpy().astype(np.float64)


def mirrored_observation(obs: dict) -> dict:
    """One env observation (a dict of arrays) reflected y -> -y; the masks are unchanged."""
    out = dict(obs)
    out["own"] = np.asarray(obs["own"], dtype=np.float32) * _OWN
    for key in ("obstacles", "agents"):
        out[key] = np.asarray(obs[key], dtype=np.float32) * _SLOT
    return out


def reflected_actions(actions: NDArray[np.float64]) -> NDArray[np.float64]:
    """Actions ``(..., 22)`` reflected y -> -y (the reflection is its own inverse)."""
    return actions * _ACTION
