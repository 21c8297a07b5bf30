"""The compiled inner loop of the shared selection: score candidates sample by sample.

:mod:`experts.selection` decodes the scene and the candidates' control points (NumPy) and calls
:func:`score_candidates`, which walks every candidate's samples once and accumulates its cost,
collision depth, limit excess and peak limit ratio (the quantities are defined in
:mod:`experts.selection`). It is compiled with Numba because a replan scores only a handful of
short candidates: as NumPy array code the work is a hundred small calls whose fixed overhead,
not arithmetic, is the cost (about 0.5 ms against about 0.03 ms here). The first call in a fresh
environment compiles it (a few seconds, then cached on disk).
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: Relative excess over a limit below which a sample is not a violation: the solver's constraint
#: tolerance (the expert's solutions sit on their limits, within about 1e-7).
LIMIT_TOL = 1e-6
#: Margin (m) of the slots' reach boxes, far above the rounding of a convex combination.
_REACH_TOL = 1e-6
#: Samples of the hover after a candidate's end, up to the prediction horizon: a committed plan is
#: flown as a hover at its end point (DESIGN section 4), and the expert's NLP keeps that hover
#: clear of every slot too (its hover planes), so a candidate ending where an obstacle will pass
#: is a collision. Spaced at most (6 - 0.3) / 12 = 0.475 s apart, no wider than a 6 s candidate's
#: own samples (0.25 s) by much.
HOLD_SAMPLES = 12


@njit(cache=True, fastmath=False)
def _slot_centre(ctrl, slot, t, horizon, seg_mats, out):  # pragma: no cover - compiled
    """Centre of slot ``slot`` at time ``t`` (held after the horizon), written into ``out``."""
    num_seg = seg_mats.shape[0]
    s = min(t, horizon) * (num_seg / horizon)
    seg = min(int(s), num_seg - 1)
    u = s - seg
    for c in range(3):
        out[c] = 0.0
    for j in range(seg_mats.shape[2]):
        mat = seg_mats[seg]
        w = mat[0, j] + u * (mat[1, j] + u * (mat[2, j] + u * mat[3, j]))
        for c in range(3):
            out[c] += w * ctrl[slot, seg + j, c]


@njit(cache=True, fastmath=False)
def _penetration(slot_half, slot, px, py, pz, centre):  # pragma: no cover - compiled
    """How deep the point (px, py, pz) is inside slot ``slot``'s inflated box around ``centre``
    (the least of the three per-axis depths; 0 outside)."""
    depth = min(
        slot_half[slot, 0] - abs(px - centre[0]),
        slot_half[slot, 1] - abs(py - centre[1]),
        slot_half[slot, 2] - abs(pz - centre[2]),
    )
    return max(depth, 0.0)


@njit(cache=True, fastmath=False)
def _box(points, lo, hi):  # pragma: no cover - compiled
    """Per axis, the least and greatest of ``points`` ``(r, 3)``, written into ``lo`` and ``hi``."""
    for ax in range(3):
        lo[ax] = hi[ax] = points[0, ax]
        for r in range(1, points.shape[0]):
            lo[ax] = min(lo[ax], points[r, ax])
            hi[ax] = max(hi[ax], points[r, ax])


@njit(cache=True, fastmath=False)
def score_candidates(
    actions,  # (k, 22) normalized actions (primer_env.core.trajectory)
    start,  # (7,) velocity, acceleration, yaw rate at the start (position and yaw are 0)
    goal,  # (3,)
    slot_ctrl,  # (n, 10, 3) obstacles first, then agents
    slot_half,  # (n, 3) inflated half sizes
    num_obstacles,  # the first slots that are obstacles (they enter the FOV term)
    basis_pos,  # (4, m, 10) unit-duration basis values, derivative orders 0..3
    basis_yaw,  # (3, m, 9) orders 0..2
    quad,  # (m,) quadrature weights for a unit duration
    seg_mats,  # (num_seg, 4, 4) power-basis matrices of the slot splines
    horizon,  # the slot splines' duration
    pos_start_inv,  # (3, 3) first three position control points from (p0, v0 T, a0 T^2)
    yaw_start_inv,  # (2, 2) first two yaw control points from (yaw0, yaw_rate0 T)
    layout,  # (4,) T_MIN, T_MAX, POS_SCALE, YAW_SCALE
    limits,  # (4,) v, a, j, yaw rate
    weights,  # (5,) yaw, final, time, fov, jerk
    cos_half_fov,
    gravity,
):  # pragma: no cover - compiled
    """Per candidate: ``cost, collision, violation, peak_ratio``, each ``(k,)``."""
    k = actions.shape[0]
    num_pos, num_yaw = basis_pos.shape[2], basis_yaw.shape[2]
    t_min, t_max, pos_scale, yaw_scale = layout[0], layout[1], layout[2], layout[3]
    pos = np.zeros((num_pos, 3))
    yaw = np.zeros(num_yaw)
    m = quad.shape[0]
    n = slot_ctrl.shape[0]
    cost = np.zeros(k)
    collision = np.zeros(k)
    violation = np.zeros(k)
    peak = np.zeros(k)
    deriv = np.zeros((4, 3))
    centre = np.zeros(3)
    exponents = (1.0, 1.0 / 2.0, 1.0 / 3.0)
    # Each slot's reach: the box of its control points (the convex hull holds the whole spline,
    # held end included) grown by its inflated half size. A candidate whose control points' box
    # misses it cannot overlap that slot at any sample, so the slot's centre is not evaluated for
    # the collision (obstacles still feed the FOV term). The result is the same, bit for bit:
    # the skipped terms are those that would not have been added.
    reach_lo = np.empty((n, 3))
    reach_hi = np.empty((n, 3))
    for o in range(n):
        _box(slot_ctrl[o], reach_lo[o], reach_hi[o])
        for ax in range(3):
            reach_lo[o, ax] = reach_lo[o, ax] - slot_half[o, ax] - _REACH_TOL
            reach_hi[o, ax] = reach_hi[o, ax] + slot_half[o, ax] + _REACH_TOL
    near = np.zeros(n, dtype=np.bool_)
    box_lo = np.empty(3)  # the candidate's control points' box
    box_hi = np.empty(3)
    for c in range(k):
        T = t_min + (actions[c, 21] + 1.0) * 0.5 * (t_max - t_min)
        # Control points (the layout of primer_env.core.trajectory): three from the start state,
        # five free ones, the last repeated twice (zero end velocity and acceleration).
        for ax in range(3):
            rhs1, rhs2 = start[ax] * T, start[3 + ax] * T * T
            for r in range(3):
                pos[r, ax] = pos_start_inv[r, 1] * rhs1 + pos_start_inv[r, 2] * rhs2
            for r in range(3, num_pos):
                pos[r, ax] = actions[c, 3 * (min(r, 7) - 3) + ax] * pos_scale
        _box(pos, box_lo, box_hi)
        for o in range(n):
            near[o] = True
            for ax in range(3):
                if box_hi[ax] < reach_lo[o, ax] or box_lo[ax] > reach_hi[o, ax]:
                    near[o] = False
                    break
        for r in range(2):
            yaw[r] = yaw_start_inv[r, 1] * start[6] * T
        for r in range(2, num_yaw):
            yaw[r] = actions[c, 15 + min(r, 7) - 2] * yaw_scale
        yaw_cost = 0.0
        jerk_cost = 0.0
        fov_cost = 0.0
        worst = 0.0
        for i in range(m):
            t = T * i / (m - 1)
            for order in range(4):
                scale = T**-order
                for ax in range(3):
                    acc = 0.0
                    for j in range(num_pos):
                        acc += basis_pos[order, i, j] * pos[j, ax]
                    deriv[order, ax] = acc * scale
            psi = 0.0
            psi_rate = 0.0
            psi_acc = 0.0
            for j in range(num_yaw):
                psi += basis_yaw[0, i, j] * yaw[j]
                psi_rate += basis_yaw[1, i, j] * yaw[j]
                psi_acc += basis_yaw[2, i, j] * yaw[j]
            psi_rate /= T
            psi_acc /= T * T
            # Limits on v, a, j (orders 1..3), then the yaw rate. Frame f is rotated by the
            # drone's yaw, which the observation does not carry, so a per-axis world limit is kept
            # as the expert keeps it: on the horizontal norm and on the vertical component.
            for order in range(1, 4):
                horizontal = np.sqrt(deriv[order, 0] ** 2 + deriv[order, 1] ** 2)
                for r in (horizontal / limits[order - 1], abs(deriv[order, 2]) / limits[order - 1]):
                    if r > 1.0 + LIMIT_TOL:
                        violation[c] += r - 1.0
                    worst = max(worst, r ** exponents[order - 1])
            r = abs(psi_rate) / limits[3]
            if r > 1.0 + LIMIT_TOL:
                violation[c] += r - 1.0
            worst = max(worst, r)
            yaw_cost += quad[i] * psi_acc * psi_acc
            jerk_cost += quad[i] * (deriv[3, 0] ** 2 + deriv[3, 1] ** 2 + deriv[3, 2] ** 2)
            px, py, pz = deriv[0, 0], deriv[0, 1], deriv[0, 2]
            ex = ey = ez = 0.0
            if num_obstacles > 0:
                # Camera (body x) axis: the minimal rotation e_z -> thrust axis, then the yaw.
                xi0, xi1, xi2 = deriv[2, 0], deriv[2, 1], deriv[2, 2] + gravity
                norm = np.sqrt(xi0 * xi0 + xi1 * xi1 + xi2 * xi2)
                if norm > 1e-9:
                    za, zb, zc = xi0 / norm, xi1 / norm, xi2 / norm
                else:
                    za, zb, zc = 0.0, 0.0, 1.0
                cy, sy = np.cos(psi), np.sin(psi)
                if zc < -1.0 + 1e-9:  # thrust straight down: the flipped chart
                    ex, ey, ez = cy, -sy, 0.0
                else:
                    inv = 1.0 / max(1.0 + zc, 1e-9)
                    lam = za * cy + zb * sy
                    ex, ey, ez = cy - lam * za * inv, sy - lam * zb * inv, -lam
            # One pass over the slots: each centre feeds the FOV term (obstacles) and the collision.
            rate = 0.0
            for o in range(n):
                if o >= num_obstacles and not near[o]:
                    continue
                _slot_centre(slot_ctrl, o, t, horizon, seg_mats, centre)
                if o < num_obstacles:
                    rx, ry, rz = centre[0] - px, centre[1] - py, centre[2] - pz
                    dist = max(np.sqrt(rx * rx + ry * ry + rz * rz), 1e-9)
                    f = cos_half_fov - (rx * ex + ry * ey + rz * ez) / dist
                    rate += f * f * f
                    if not near[o]:
                        continue
                collision[c] += _penetration(slot_half, o, px, py, pz, centre)
            fov_cost += quad[i] * rate
        # The hover at p(T) until the horizon (collision only: it adds nothing to the cost).
        px, py, pz = deriv[0, 0], deriv[0, 1], deriv[0, 2]  # deriv holds the last sample now
        for h in range(1, HOLD_SAMPLES + 1):
            t = T + (horizon - T) * h / HOLD_SAMPLES
            if t <= T:
                break
            for o in range(n):
                if not near[o]:
                    continue
                _slot_centre(slot_ctrl, o, t, horizon, seg_mats, centre)
                collision[c] += _penetration(slot_half, o, px, py, pz, centre)
        final = 0.0
        for ax in range(3):
            final += (deriv[0, ax] - goal[ax]) ** 2
        cost[c] = (
            weights[0] * T * yaw_cost
            + weights[1] * final
            + weights[2] * T
            + weights[3] * T * fov_cost
            + weights[4] * T * jerk_cost
        )
        peak[c] = worst
    return cost, collision, violation, peak
