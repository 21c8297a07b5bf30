"""What an expert plans from: one drone's observation decoded into frame f.

The observation (``primer_env.observation``) is relative: frame f has its origin at the drone's
position at the replanning point A and is rotated by its yaw there, so the start is ``p0 = 0``,
``yaw0 = 0``; velocity, acceleration, yaw rate and goal are read from ``own``; every filled
obstacle / agent slot gives the 10 control points of its predicted centre over the next 6 s and
its box size.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from experts.config import ExpertConfig
from primer_env.core.trajectory import (
    ACC_SCALE,
    GOAL_SCALE,
    VEL_SCALE,
    YAW_RATE_SCALE,
    FlatState,
)
from primer_env.observation import OBS_KEYS, OWN_DIM, SLOT_DIM, decode_ctrl

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Scene:
    """A planning problem in frame f.

    Attributes:
        start: the flat state at A (position 0, yaw 0).
        goal: the goal in frame f, as the observation clips it (to GOAL_SCALE, 10 m).
        obstacle_ctrl / obstacle_size: ``(k, 10, 3)`` predicted centres (B-spline over 6 s) and
            ``(k, 3)`` box sizes of the known obstacles.
        agent_ctrl / agent_size: the same for the other drones.
    """

    start: FlatState
    goal: FloatArray
    obstacle_ctrl: FloatArray
    obstacle_size: FloatArray
    agent_ctrl: FloatArray
    agent_size: FloatArray

    @property
    def shape(self) -> tuple[int, int]:
        return len(self.obstacle_ctrl), len(self.agent_ctrl)


def scene_from_observation(obs: dict) -> Scene:
    """Decode one drone's observation; raises ``ValueError`` naming what is wrong."""
    if not isinstance(obs, dict):
        raise ValueError(f"observation must be a dict with keys {OBS_KEYS}, got {type(obs).__name__}")
    missing = [k for k in OBS_KEYS if k not in obs]
    if missing:
        raise ValueError(f"observation lacks {missing}; expected keys {OBS_KEYS}")
    arrays = {k: np.asarray(obs[k], dtype=float) for k in OBS_KEYS}
    if arrays["own"].shape != (OWN_DIM,):
        raise ValueError(f"observation['own'] must have shape ({OWN_DIM},), got {arrays['own'].shape}")
    for group in ("obstacles", "agents"):
        slots, mask = arrays[group], arrays[f"{group}_mask"]
        if slots.ndim != 2 or slots.shape[1] != SLOT_DIM or mask.shape != (len(slots),):
            raise ValueError(
                f"observation['{group}'] must be (slots, {SLOT_DIM}) with a (slots,) mask, "
                f"got {slots.shape} and {mask.shape}"
            )
    for key, arr in arrays.items():
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"observation['{key}'] has non-finite values")
        if np.any(np.abs(arr) > 1.0 + 1e-6):  # the env's Box(-1, 1): a scale was not applied
            raise ValueError(
                f"observation['{key}'] has values outside [-1, 1] (max |x| {np.abs(arr).max():.3g})"
            )
    for group in ("obstacles", "agents"):
        mask = arrays[f"{group}_mask"]
        if not np.all((mask == 0.0) | (mask == 1.0)):
            bad = mask[(mask != 0.0) & (mask != 1.0)]
            raise ValueError(f"observation['{group}_mask'] must hold 0 or 1 per slot, got {bad[:3].tolist()}")
    own = arrays["own"]
    start = FlatState(
        np.zeros(3), own[0:3] * VEL_SCALE, own[3:6] * ACC_SCALE, 0.0, float(own[6] * YAW_RATE_SCALE)
    )
    decoded = {}
    for group in ("obstacles", "agents"):
        decoded[group] = decode_ctrl(arrays[group][arrays[f"{group}_mask"] == 1.0])
    return Scene(start, own[7:10] * GOAL_SCALE, *decoded["obstacles"], *decoded["agents"])


def within_planning_radius(scene: Scene, radius: float) -> Scene:
    """``scene`` with its goal clipped to ``radius`` from the start (docs/design.md: G is the
    goal clipped to the planning radius). The observation clips it to GOAL_SCALE (10 m), the
    default radius, so only a smaller one changes it."""
    dist = float(np.linalg.norm(scene.goal))
    if dist <= radius:
        return scene
    return dataclasses.replace(scene, goal=scene.goal * (radius / dist))


def without_slots(scene: Scene, keep: NDArray[np.bool_]) -> Scene:
    """``scene`` with only the slots where ``keep`` ``(k + n,)`` (obstacles first) is true."""
    k = len(scene.obstacle_ctrl)
    ko, ka = keep[:k], keep[k:]
    return dataclasses.replace(
        scene,
        obstacle_ctrl=scene.obstacle_ctrl[ko],
        obstacle_size=scene.obstacle_size[ko],
        agent_ctrl=scene.agent_ctrl[ka],
        agent_size=scene.agent_size[ka],
    )


def inflated_half_sizes(scene: Scene, cfg: ExpertConfig) -> FloatArray:
    """Half edges ``(k + n, 3)`` of the boxes a trajectory must keep its centre out of, obstacles
    first, then agents: each slot's half size plus half the drone's and ``cfg.margin``, and for
    the obstacles ``cfg.prediction_margin`` more (their centres are extrapolated from noisy
    detections; the agents' are the trajectories they shared). The expert's constraints and the
    selection's collision test use the same boxes."""
    half = np.concatenate([scene.obstacle_size, scene.agent_size]) / 2.0 + cfg.drone_size / 2.0 + cfg.margin
    half[: len(scene.obstacle_size)] += cfg.prediction_margin
    return half
