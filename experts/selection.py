"""Score candidate trajectories on one observation and pick the best: the shared selection function.

A planner that proposes several trajectories (the student's K outputs, or any list of actions)
needs one rule to choose among them. This module evaluates, in NumPy and for all candidates at
once, what the expert optimizes (DESIGN section 9) on samples of each candidate in frame f:

    cost      = c_yaw * int yaw''^2 + c_final * |p(T) - G|^2 + c_time * T + c_fov * int sum_i f_i^3
    collision = sum over samples and known obstacles / agents of the box penetration depth (m)
    violation = sum over samples of the relative excess over the v, a, j, yaw-rate limits

and ranks by ``score = cost + PENALTY * (collision + violation)``. The pick is the lowest score
among the collision-free candidates, or the lowest score overall when none is collision-free.

:func:`select` also offers each candidate that exceeds a limit *slowed down*: its total time
stretched by the factor that brings its peak velocity, acceleration, jerk and yaw rate within
the limits (they scale as 1/s, 1/s^2, 1/s^3, 1/s; the start state is kept, so this is a first-order
repair, checked again like any candidate). A learned planner's near-miss in timing then costs a
slower trajectory instead of the choice of a worse path.
The boxes are inflated like the expert's (drone half size + margin), and the obstacles follow
their predicted splines from the observation, held at the end of the 6 s horizon.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from experts.config import ExpertConfig
from experts.scene import Scene, scene_from_observation
from primer_env.core.bspline import BSpline, segment_matrices
from primer_env.core.camera import attitude_from_flat
from primer_env.core.cost import cos_off_axis, fov_rate
from primer_env.core.trajectory import (
    NUM_FREE_POS,
    NUM_POS_CTRL,
    NUM_SEG,
    NUM_YAW_CTRL,
    POS_DEGREE,
    POS_SCALE,
    T_MAX,
    YAW_DEGREE,
    YAW_SCALE,
    action_from_duration,
    duration_from_action,
    start_inverse,
)
from primer_env.observation import HORIZON

FloatArray = NDArray[np.float64]
#: Weight of one metre of penetration (or one unit of relative limit excess) against the cost.
PENALTY = 1e4
#: Samples per candidate over its duration (odd: Simpson's rule).
NUM_SAMPLES = 25


@dataclass(frozen=True)
class Scores:
    """Per-candidate evaluation, arrays of shape ``(k,)``; ``best`` is the chosen index."""

    cost: FloatArray
    collision: FloatArray
    violation: FloatArray
    score: FloatArray
    best: int
    peak_ratio: FloatArray  # max over samples of |v|/v_max, sqrt(|a|/a_max), cbrt(|j|/j_max), |yaw rate|/max


@functools.cache
def _basis_tables() -> tuple[FloatArray, FloatArray]:
    """Basis values of every derivative at the normalized sample times (duration-1 splines).

    Position ``(4, NUM_SAMPLES, 10)`` (derivative orders 0..3), yaw ``(3, NUM_SAMPLES, 9)``.
    Derivatives of a duration-T trajectory are these divided by ``T ** order``.
    """
    u = np.linspace(0.0, 1.0, NUM_SAMPLES)
    pos = np.stack([_unit_basis(POS_DEGREE, NUM_POS_CTRL, u, nu) for nu in range(4)])
    yaw = np.stack([_unit_basis(YAW_DEGREE, NUM_YAW_CTRL, u, nu) for nu in range(3)])
    for arr in (pos, yaw):
        arr.setflags(write=False)
    return pos, yaw


def _unit_basis(degree: int, n: int, u: FloatArray, nu: int) -> FloatArray:
    unit = np.eye(n)
    return np.stack([BSpline(unit[i], degree, 1.0)(u, nu) for i in range(n)], axis=1)


@functools.cache
def _simpson_weights() -> FloatArray:
    w = np.ones(NUM_SAMPLES)
    w[1:-1:2], w[2:-1:2] = 4.0, 2.0
    w /= 3.0 * (NUM_SAMPLES - 1)  # times the duration gives dt-weighted quadrature
    w.setflags(write=False)
    return w


def candidate_ctrl(scene: Scene, actions: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Frame-f control points of each action: position ``(k, 10, 3)``, yaw ``(k, 9)``, ``T (k,)``."""
    k = len(actions)
    duration = duration_from_action(actions[:, 21])
    st = scene.start
    rhs = np.stack([np.zeros((k, 3)), st.v * duration[:, None], st.a * duration[:, None] ** 2], axis=1)
    pos = np.empty((k, NUM_POS_CTRL, 3))
    pos[:, :3] = np.einsum("ij,kjc->kic", start_inverse(POS_DEGREE, 2), rhs)
    free = actions[:, :15].reshape(k, NUM_FREE_POS, 3) * POS_SCALE
    pos[:, 3:8], pos[:, 8], pos[:, 9] = free, free[:, -1], free[:, -1]
    yaw_rhs = np.stack([np.zeros(k), st.yaw_rate * duration], axis=1)
    yaw = np.empty((k, NUM_YAW_CTRL))
    yaw[:, :2] = yaw_rhs @ start_inverse(YAW_DEGREE, 1).T
    yaw[:, 2:8] = actions[:, 15:21] * YAW_SCALE
    yaw[:, 8] = yaw[:, 7]
    return pos, yaw, duration


class _Kinematics(NamedTuple):
    """Samples ``(k, m, ...)`` of the candidates in frame f, and their limit checks."""

    p: FloatArray
    a: FloatArray
    psi: FloatArray
    psi_acc: FloatArray
    duration: FloatArray
    violation: FloatArray
    peak_ratio: FloatArray


def _kinematics(scene: Scene, actions: FloatArray, cfg: ExpertConfig) -> _Kinematics:
    pos, yaw, duration = candidate_ctrl(scene, actions)
    bp, by = _basis_tables()
    inv_t = 1.0 / duration[:, None, None]
    v = (bp[1] @ pos) * inv_t
    a = (bp[2] @ pos) * inv_t**2
    j = (bp[3] @ pos) * inv_t**3
    psi_rate = (yaw @ by[1].T) * inv_t[:, :, 0]
    lim = cfg.limits
    ratios = [(np.abs(x) / limit).reshape(len(x), -1) for x, limit in
              ((v, lim.v), (a, lim.a), (j, lim.j), (psi_rate, lim.yaw_rate))]  # fmt: skip
    violation = sum(np.maximum(r - 1.0, 0.0).sum(axis=1) for r in ratios)
    # Peak ratios as time factors: v, a, j, yaw rate scale as 1/s, 1/s^2, 1/s^3, 1/s.
    peak = np.max(
        np.stack([r.max(axis=1) ** (1.0 / e) for r, e in zip(ratios, (1, 2, 3, 1), strict=True)]), axis=0
    )
    return _Kinematics(
        bp[0] @ pos, a, yaw @ by[0].T, (yaw @ by[2].T) * inv_t[:, :, 0] ** 2, duration, violation, peak
    )


def _checked(actions: ArrayLike) -> FloatArray:
    actions = np.asarray(actions, dtype=float)
    if actions.ndim != 2 or actions.shape[1] != 22 or len(actions) == 0:
        raise ValueError(f"actions must have shape (k >= 1, 22), got {actions.shape}")
    if not np.all(np.isfinite(actions)) or np.any(np.abs(actions) > 1.0 + 1e-6):
        raise ValueError("actions must be finite and within [-1, 1]")
    return actions


def evaluate(obs: dict, actions: ArrayLike, config: ExpertConfig | None = None) -> Scores:
    """Score ``actions`` ``(k, 22)`` proposed for observation ``obs``; see the module docstring."""
    cfg = config or _default_config()
    actions = _checked(actions)
    scene = scene_from_observation(obs)
    return _score(scene, _kinematics(scene, actions, cfg), cfg)


def _score(scene: Scene, kin: _Kinematics, cfg: ExpertConfig) -> Scores:
    p, duration = kin.p, kin.duration
    quad = _simpson_weights()[None, :] * duration[:, None]  # (k, m)
    times = np.linspace(0.0, 1.0, NUM_SAMPLES)[None, :] * duration[:, None]
    obstacles = _slot_positions(scene.obstacle_ctrl, times)  # (k, m, n_obs, 3)
    agents = _slot_positions(scene.agent_ctrl, times)
    w = cfg.weights
    cost = w.yaw * np.sum(quad * kin.psi_acc**2, axis=1)
    cost += w.final * np.sum((p[:, -1] - scene.goal) ** 2, axis=-1) + w.time * duration
    if len(scene.obstacle_ctrl):
        k, m = times.shape
        rot = attitude_from_flat(kin.a.reshape(-1, 3), kin.psi.reshape(-1))
        cos = cos_off_axis(rot, p.reshape(-1, 3), obstacles.reshape(k * m, -1, 3))
        cost += w.fov * np.sum(quad * fov_rate(cos, cfg.fov_x_deg).reshape(k, m), axis=1)
    half = cfg.drone_size / 2.0 + cfg.margin
    collision = _penetration(p, obstacles, scene.obstacle_size / 2.0 + half)
    collision += _penetration(p, agents, scene.agent_size / 2.0 + half)
    score = cost + PENALTY * (collision + kin.violation)
    free_of_collision = collision <= 0.0
    pool = np.where(free_of_collision, score, np.inf) if free_of_collision.any() else score
    return Scores(cost, collision, kin.violation, score, int(np.argmin(pool)), kin.peak_ratio)


@functools.cache
def _default_config() -> ExpertConfig:
    return ExpertConfig()


#: Margin on the stretch factor (the start state is held, so the scaling is not exact).
STRETCH_MARGIN = 1.05


def stretched(actions: FloatArray, factor: FloatArray) -> FloatArray:
    """``actions`` with their total time multiplied by ``factor`` (capped at the maximum time)."""
    out = np.array(actions, dtype=float)
    out[:, 21] = action_from_duration(np.minimum(duration_from_action(out[:, 21]) * factor, T_MAX))
    return out


def select(obs: dict, actions: ArrayLike, config: ExpertConfig | None = None) -> FloatArray:
    """The trajectory to fly: the best of ``actions`` and of their slowed-down versions.

    Returns the chosen action (22,) (see the module docstring).
    """
    cfg = config or _default_config()
    actions = _checked(actions)
    scene = scene_from_observation(obs)
    kin = _kinematics(scene, actions, cfg)
    slow = kin.violation > 0.0
    if slow.any():  # one scoring pass over the candidates and their repaired versions
        repaired = stretched(actions[slow], np.maximum(kin.peak_ratio[slow] * STRETCH_MARGIN, 1.0))
        actions = np.concatenate([actions, repaired])
        kin = _kinematics(scene, actions, cfg)
    return actions[_score(scene, kin, cfg).best]


def _slot_positions(ctrl: FloatArray, times: FloatArray) -> FloatArray:
    """Predicted centres ``(k, m, n, 3)`` of ``n`` slots (``ctrl (n, 10, 3)``) at ``times (k, m)``."""
    k, m = times.shape
    if len(ctrl) == 0:
        return np.zeros((k, m, 0, 3))
    # Power-basis evaluation per segment (a fixed window of 4 control points), cheaper than the
    # general Cox-de Boor recursion at these few times.
    s = np.minimum(times.ravel(), HORIZON) * (NUM_SEG / HORIZON)
    seg = np.minimum(s.astype(np.int64), NUM_SEG - 1)
    u = s - seg
    powers = np.stack([np.ones_like(u), u, u * u, u * u * u], axis=1)
    weights = np.einsum("tk,tkj->tj", powers, segment_matrices(POS_DEGREE, NUM_SEG)[seg])  # (t, 4)
    window = ctrl[:, seg[:, None] + np.arange(POS_DEGREE + 1)]  # (n, t, 4, 3)
    return np.einsum("tj,ntjc->tnc", weights, window).reshape(k, m, len(ctrl), 3)


def _penetration(p: FloatArray, centres: FloatArray, half: FloatArray) -> FloatArray:
    """Sum over samples and slots of the overlap depth of the drone centre with inflated boxes."""
    if centres.shape[2] == 0:
        return np.zeros(len(p))
    depth = half[None, None] - np.abs(p[:, :, None, :] - centres)  # (k, m, n, 3)
    return np.sum(np.maximum(np.min(depth, axis=-1), 0.0), axis=(1, 2))
