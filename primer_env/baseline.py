"""A naive straight-to-goal planner: a reference point for the metrics, not an avoidance method.

It reads only the ``own`` entries of the observation: the free control points are spread evenly
on the segment from A to the (clipped) goal, the yaw looks toward the goal, and the total time
gives an average speed of ``speed`` m/s. It ignores obstacles and other drones; with deconfliction
on, the environment still keeps the drones apart by reverting conflicting plans.
"""

from __future__ import annotations

import numpy as np

from primer_env.core.trajectory import (
    ACTION_DIM,
    GOAL_SCALE,
    NUM_FREE_POS,
    POS_SCALE,
    T_MAX,
    T_MIN,
    YAW_SCALE,
    action_from_duration,
)


def straight_to_goal(obs: dict[str, np.ndarray], speed: float = 1.0) -> np.ndarray:
    """The 22-number action flying from A toward the goal at about ``speed`` m/s."""
    if not speed > 0:
        raise ValueError(f"speed must be > 0 m/s, got {speed}")
    goal = np.asarray(obs["own"][7:10], float) * GOAL_SCALE  # in frame f
    dist = float(np.linalg.norm(goal))
    action = np.zeros(ACTION_DIM)
    fractions = np.arange(1, NUM_FREE_POS + 1) / NUM_FREE_POS
    action[:15] = (fractions[:, None] * goal[None, :]).ravel() / POS_SCALE
    heading = np.arctan2(goal[1], goal[0]) if dist > 1e-3 else 0.0
    action[15:21] = heading / YAW_SCALE
    action[21] = action_from_duration(float(np.clip(dist / speed + 0.5, T_MIN, T_MAX)))
    return action
