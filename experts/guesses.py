"""Initial guesses for the experts: position paths, a yaw that looks at the obstacles, and
PARM's fixed total time and separating planes.

Position guesses (frame f, start at the origin): the straight line to the goal, then detours that
bulge sideways (left, right) and vertically (up, down) by ``detour`` metres in the middle, a wider
sideways pair, two diagonal detours and two shorter straight moves. The yaw guess turns toward
the nearest obstacle's predicted position at mid-horizon (toward the goal when there is none).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from primer_env.core.bspline import BSpline, bezier_matrices
from primer_env.core.trajectory import NUM_SEG, POS_DEGREE, T_MAX, T_MIN, FlatState, start_ctrl
from primer_env.observation import HORIZON

FloatArray = NDArray[np.float64]
_CORNERS = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T.astype(float)
_BULGE = np.array([0.35, 0.8, 1.0, 0.8, 0.0])  # q3..q7: the detour's profile, zero at the goal


def min_time(distance: float, v_max: float, a_max: float) -> float:
    """Rest-to-rest minimum time of a double integrator over ``distance`` (bang-coast-bang)."""
    if distance <= v_max**2 / a_max:
        return 2.0 * float(np.sqrt(distance / a_max))
    return distance / v_max + v_max / a_max


def min_time_from(distance: float, v0: float, v_max: float, a_max: float) -> float:
    """Minimum time of a double integrator from speed ``v0`` (toward the target when positive)
    to rest ``distance`` >= 0 ahead, within ``|v| <= v_max`` and ``|a| <= a_max``."""
    v0 = float(np.clip(v0, -v_max, v_max))  # the limits hold at the start already, up to rounding
    stop = v0 * abs(v0) / (2.0 * a_max)  # signed distance covered while braking to rest
    if stop > distance:  # too fast to stop in time: brake, then come back rest to rest
        return v0 / a_max + min_time(stop - distance, v_max, a_max)
    peak = np.sqrt(a_max * distance + 0.5 * v0 * v0)  # accelerate to the peak, then brake
    if peak <= v_max:
        return float((2.0 * peak - v0) / a_max)
    ramps = (v_max * v_max - 0.5 * v0 * v0) / a_max  # distance of both ramps, to and from v_max
    return float((2.0 * v_max - v0) / a_max + (distance - ramps) / v_max)


def total_time_guess(goal: FloatArray, v0: FloatArray, v_max: float, a_max: float, factor: float) -> float:
    """``factor`` x the double-integrator minimum time from velocity ``v0`` to rest at ``goal``
    (frame f), within [T_MIN, T_MAX]: PARM's fixed total time.

    The limits are held as the NLP holds them (frame f is rotated by the unobserved yaw): on the
    horizontal norm and on the vertical component. Horizontally the time is that along the
    goal's direction or that of undoing the motion across it, whichever is longer.
    """
    goal, v0 = np.asarray(goal, float), np.asarray(v0, float)
    flat = float(np.linalg.norm(goal[:2]))
    along = goal[:2] / flat if flat > 1e-9 else np.zeros(2)
    v_along = float(v0[:2] @ along)
    v_across = float(np.linalg.norm(v0[:2] - v_along * along))
    vertical = min_time_from(abs(float(goal[2])), float(np.sign(goal[2]) * v0[2]), v_max, a_max)
    across = min_time_from(0.0, v_across, v_max, a_max)  # stop the motion across, come back
    needed = max(min_time_from(flat, v_along, v_max, a_max), across, vertical)
    return float(np.clip(factor * needed, T_MIN, T_MAX))


MAX_GUESSES = 11
# Where the free control points q3..q6 sit along the curve (their Greville abscissae, as a
# fraction of T); q7 = q8 = q9 is the end point.
_GREVILLE = np.array([2.0, 3.0, 4.0, 5.0]) / NUM_SEG
_PEAK_SPEED = 1.875  # max of the quintic rest-to-rest profile's speed, in units of distance / T


def _profile(tau: FloatArray) -> FloatArray:
    """Quintic rest-to-rest progress 10 t^3 - 15 t^4 + 6 t^5 (zero velocity and acceleration at
    both ends)."""
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


def position_guesses(
    goal: FloatArray, count: int, total_time: float, v_max: float, detour: float = 1.5
) -> list[FloatArray]:
    """``count`` (at most :data:`MAX_GUESSES`) distinct guesses of the free points ``q3..q7``.

    Each follows a smooth rest-to-rest profile that respects ``v_max`` over ``total_time``, so it
    heads toward the goal but stops short when the goal is farther than that allows (a plan
    only has to make progress; the next one continues). Detours bulge sideways or vertically.
    """
    dist = float(np.linalg.norm(goal))
    reach = min(dist, 0.8 * v_max * total_time / _PEAK_SPEED)
    end = goal * (reach / dist) if dist > 1e-9 else np.zeros(3)
    heading = end[:2] / max(float(np.linalg.norm(end[:2])), 1e-6)
    side = np.array([-heading[1], heading[0], 0.0])
    up = np.array([0.0, 0.0, 1.0])
    # (offset direction, fraction of the reach): straight, detours, then shorter moves that stop
    # before a crossing obstacle (the only clear choice for PARM's fixed planes at times).
    shapes = [
        (np.zeros(3), 1.0),
        (side, 1.0),
        (-side, 1.0),
        (up, 1.0),
        (-up, 1.0),
        (2.0 * side, 1.0),
        (-2.0 * side, 1.0),
        (side + up, 1.0),
        (-side - up, 1.0),
        (np.zeros(3), 0.5),
        (np.zeros(3), 0.2),
    ]
    if count > len(shapes):
        raise ValueError(f"at most {len(shapes)} distinct guesses, asked for {count}")
    tau = np.append(_GREVILLE, 1.0)
    bulge = (np.sin(np.pi * _profile(tau)) * min(1.0, detour))[:, None]
    scale = min(detour, max(reach, 0.5))  # detours no wider than the path is long
    return [
        _profile(tau)[:, None] * (frac * end)[None, :] + bulge * (scale * off)[None, :]
        for off, frac in shapes[:count]
    ]


def yaw_guess(obstacle_ctrl: FloatArray, goal: FloatArray) -> float:
    """A heading (rad, frame f) toward the nearest obstacle at mid-horizon, else the goal."""
    if len(obstacle_ctrl):
        mid = np.array([BSpline(c, POS_DEGREE, HORIZON)(HORIZON / 2.0)[0] for c in obstacle_ctrl])
        target = mid[np.argmin(np.linalg.norm(mid, axis=1))]
    else:
        target = goal
    return float(np.arctan2(target[1], target[0])) if np.linalg.norm(target[:2]) > 1e-6 else 0.0


def guess_ctrl(start: FlatState, free: FloatArray, total_time: float) -> FloatArray:
    """All 10 position control points of a guess."""
    q_start, _ = start_ctrl(start, total_time)
    return np.vstack([q_start, free, free[-1], free[-1]])


def slot_boxes(
    total_time: float, slot_ctrl: FloatArray, half: FloatArray, speed: FloatArray, samples: int
) -> FloatArray:
    """The corners of each slot's inflated boxes that a separating plane must clear, per
    (slot, piece): ``(slots, NUM_SEG + 1, samples * 8, 3)``. A piece is a segment of the plan
    (``total_time / NUM_SEG`` long), or the hover at its end point from ``total_time`` to the
    horizon; each box is grown by the slot's motion over its share of the piece. They depend on
    the plan's duration only, so every guess of one duration shares them."""
    t0 = np.append(np.arange(NUM_SEG) * total_time / NUM_SEG, total_time)
    span = np.append(np.full(NUM_SEG, total_time / NUM_SEG), HORIZON - total_time)
    times = t0[:, None] + span[:, None] * (np.arange(samples) + 0.5) / samples  # (pieces, samples)
    out = np.empty((len(slot_ctrl), NUM_SEG + 1, samples, 8, 3))
    for o, c in enumerate(slot_ctrl):
        centres = BSpline(c, POS_DEGREE, HORIZON)(times.ravel()).reshape(NUM_SEG + 1, samples, 1, 3)
        grow = half[o] + speed[o] * (span / samples / 2.0)[:, None]  # (pieces, 3)
        out[o] = centres + _CORNERS[None, None] * grow[:, None, None, :]
    return out.reshape(len(slot_ctrl), NUM_SEG + 1, samples * 8, 3)


def separating_planes(ctrl: FloatArray, boxes: FloatArray) -> tuple[FloatArray, int]:
    """One plane ``(n, d)`` per (slot, piece) with ``n.x + d <= -1`` on the guess's piece (a
    segment's Bernstein points, or the end point for the hover) and ``n.w + d >= 1`` on the slot's
    boxes (``boxes`` from :func:`slot_boxes`) where the two are separable along the line between
    their centres; elsewhere the plane through the boxes' near face (PARM then has to push the
    trajectory out). Returns the planes ``(slots * (NUM_SEG + 1) * 4,)`` and how many (slot,
    piece) pairs of the guess were not separable (its collisions, roughly).
    """
    bez = np.einsum(
        "jab,jbd->jad",
        bezier_matrices(POS_DEGREE, NUM_SEG, 1)[:, 0],
        np.stack([ctrl[j : j + 4] for j in range(NUM_SEG)]),
    )  # (segments, 4, 3)
    pieces = np.concatenate([bez, np.broadcast_to(ctrl[-1], (1, 4, 3))])  # (pieces, 4, 3)
    n_hat = boxes.mean(axis=2) - pieces.mean(axis=1)[None]  # (slots, pieces, 3)
    n_hat /= np.maximum(np.linalg.norm(n_hat, axis=2, keepdims=True), 1e-9)
    p_traj = np.einsum("jkd,ojd->ojk", pieces, n_hat).max(axis=2)
    p_obst = np.einsum("ojkd,ojd->ojk", boxes, n_hat).min(axis=2)
    gap = p_obst - p_traj
    separable = gap > 1e-3
    scale = np.where(separable, 2.0 / np.where(separable, gap, 1.0), 2.0 / 0.05)
    mid = np.where(separable, 0.5 * (p_traj + p_obst), p_obst - 0.025)
    planes = np.concatenate([n_hat * scale[..., None], (-mid * scale)[..., None]], axis=2)
    return planes.ravel(), int(np.sum(~separable))
