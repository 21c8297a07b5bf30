"""The compiled inner loop of the shared selection: score candidates sample by sample.

:mod:`experts.selection` decodes the scene and the candidates' control points (NumPy) and calls
:func:`score_candidates`, which walks every candidate's samples once and accumulates its cost,
collision depth, limit excess and peak limit ratio (the quantities are defined in
:mod:`experts.selection`). The collision test also covers the time between samples
(:func:`_depth_since`): 25 samples are 0.25 s apart on a 6 s candidate, time enough to cross a
0.5 m box's corner unseen. The limits are still tested at the samples only.

It is compiled with Numba because a replan scores only a handful of
short candidates: as NumPy array code the work is a hundred small calls whose fixed overhead,
not arithmetic, is the cost (about 0.5 ms against about 0.03 ms here). For the same reason the
helpers called per sample and slot are inlined into the loop (``inline="always"``, in Numba's IR):
called, their argument passing cost as much as their arithmetic, and a sample-only score of 12
candidates in a crowded 8-drone exchange took 0.33-0.42 ms against 0.20-0.23 ms inlined (the
same numbers, bit for bit). The first call in a fresh environment compiles it (a few seconds,
then cached on disk).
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
#: flown as a hover at its end point (docs/design.md#the-trajectory), and the expert's NLP keeps that hover
#: clear of every slot too (its hover planes), so a candidate ending where an obstacle will pass
#: is a collision. Spaced at most (6 - 0.3) / 12 = 0.475 s apart, no wider than a 6 s candidate's
#: own samples (0.25 s) by much.
HOLD_SAMPLES = 12
#: Halvings of an interval between two clear samples whose clearance bound does not prove it clear
#: (:func:`_depth_since`): with a relative speed bound of 4 m/s and 0.25 s between samples, an
#: interval still uncertain after 7 halvings is charged a depth of at most 4 mm.
GAP_DEPTH = 7


@njit(cache=True, fastmath=False, inline="always")
def _point(ctrl, t, duration, seg_mats, out):  # pragma: no cover - compiled
    """Point at time ``t`` (held after ``duration``) of the spline with control points ``ctrl``
    ``(10, 3)`` over ``[0, duration]``, written into ``out``."""
    num_seg = seg_mats.shape[0]
    s = min(max(t, 0.0), duration) * (num_seg / duration)
    seg = min(int(s), num_seg - 1)
    u = s - seg
    for c in range(3):
        out[c] = 0.0
    for j in range(seg_mats.shape[2]):
        mat = seg_mats[seg]
        w = mat[0, j] + u * (mat[1, j] + u * (mat[2, j] + u * mat[3, j]))
        for c in range(3):
            out[c] += w * ctrl[seg + j, c]


@njit(cache=True, fastmath=False)
def _segment_speeds(ctrl, duration, seg_mats, out):  # pragma: no cover - compiled
    """Per segment and axis, a bound on the spline's ``|d/dt|`` (``out`` ``(num_seg, 3)``).

    A cubic segment ``a0 + a1 u + a2 u^2 + a3 u^3`` has the derivative Bezier points ``a1``,
    ``a1 + a2`` and ``a1 + 2 a2 + 3 a3`` (in ``u``), whose hull holds the derivative.
    """
    num_seg = seg_mats.shape[0]
    for seg in range(num_seg):
        mat = seg_mats[seg]
        for c in range(3):
            a1 = a2 = a3 = 0.0
            for j in range(seg_mats.shape[2]):
                q = ctrl[seg + j, c]
                a1 += mat[1, j] * q
                a2 += mat[2, j] * q
                a3 += mat[3, j] * q
            bound = max(abs(a1), abs(a1 + a2), abs(a1 + 2.0 * a2 + 3.0 * a3))
            out[seg, c] = bound * num_seg / duration


@njit(cache=True, fastmath=False, inline="always")
def _interval_rate(drone_speeds, T, slot_speeds, horizon, a, b):  # pragma: no cover - compiled
    """A bound on how fast the drone-slot clearance changes on ``[a, b]``: per axis the largest
    speed bounds of the segments the interval touches (the drone's up to ``T``, the slot's up to
    the horizon: both are still after), summed, then the largest over the axes."""
    num_seg = drone_speeds.shape[0]
    rate = 0.0
    for c in range(3):
        total = 0.0
        for speeds, duration in ((drone_speeds, T), (slot_speeds, horizon)):
            if a >= duration:
                continue
            lo = min(int(a * num_seg / duration), num_seg - 1)
            hi = min(int(min(b, duration) * num_seg / duration), num_seg - 1)
            fastest = 0.0
            for seg in range(lo, hi + 1):
                fastest = max(fastest, speeds[seg, c])
            total += fastest
        rate = max(rate, total)
    return rate


@njit(cache=True, fastmath=False, inline="always")
def _clearance(slot_half, slot, px, py, pz, centre):  # pragma: no cover - compiled
    """Signed clearance of the point (px, py, pz) from slot ``slot``'s inflated box around
    ``centre``: the largest per-axis gap, negative inside (minus the penetration depth). It is
    1-Lipschitz in the max norm, which :func:`_depth_since` relies on."""
    return max(
        abs(px - centre[0]) - slot_half[slot, 0],
        abs(py - centre[1]) - slot_half[slot, 1],
        abs(pz - centre[2]) - slot_half[slot, 2],
    )


@njit(cache=True, fastmath=False, inline="always")
def _push(stack, row, a, b, s_a, s_b, level):  # pragma: no cover - compiled
    stack[row, 0], stack[row, 1], stack[row, 2], stack[row, 3], stack[row, 4] = a, b, s_a, s_b, level


@njit(cache=True, fastmath=False, inline="always")
def _depth_since(
    pos,
    T,
    drone_speeds,
    slot_ctrl,
    slot,
    slot_speeds,
    slot_half,
    seg_mats,
    horizon,
    last_t,
    t,
    last_clear,
    px,
    py,
    pz,
    point,
    centre,
    stack,
    between,
):  # pragma: no cover - compiled
    """The collision depth that the sample at ``t`` (the drone at ``(px, py, pz)``, the slot's
    centre in ``centre``) adds for slot ``slot``, recording its clearance in ``last_clear``.

    That is its own penetration, or, when it and the sample before (at ``last_t``, clearance
    ``last_clear[slot]``; ``last_t < 0``: none) are both clear, the depth of a pass between them.
    On an interval ``[a, b]`` the clearance changes no faster than ``rate``
    (:func:`_interval_rate`), so it is at least ``(s_a + s_b - rate (b - a)) / 2``. Where that
    bound is not positive the interval is halved, down to :data:`GAP_DEPTH` halvings; a midpoint
    inside the box gives its depth, and an interval still uncertain at the last level gives the
    bound's deficit (at most ``rate (b - a) / 2`` of the first interval over ``2 ** GAP_DEPTH``),
    so a pass between samples is never scored clear. ``stack`` ``(GAP_DEPTH + 2, 5)`` is scratch
    space for the halving (allocated once per call of :func:`score_candidates`). With ``between``
    false only the sample's own penetration is returned.
    """
    clear = _clearance(slot_half, slot, px, py, pz, centre)
    before = last_clear[slot]
    last_clear[slot] = clear
    if clear <= 0.0:
        return -clear
    if not between or last_t < 0.0 or before <= 0.0:
        return 0.0
    _push(stack, 0, last_t, t, before, clear, 0.0)
    top = 1
    worst = 0.0
    while top > 0:
        top -= 1
        a, b, s_a, s_b, level = stack[top]
        slack = s_a + s_b - _interval_rate(drone_speeds, T, slot_speeds[slot], horizon, a, b) * (b - a)
        if slack > 0.0:
            continue
        if level >= GAP_DEPTH:
            worst = max(worst, -0.5 * slack)
            continue
        mid = 0.5 * (a + b)
        _point(pos, mid, T, seg_mats, point)
        _point(slot_ctrl[slot], mid, horizon, seg_mats, centre)
        s_m = _clearance(slot_half, slot, point[0], point[1], point[2], centre)
        if s_m <= 0.0:
            return -s_m
        _push(stack, top, a, mid, s_a, s_m, level + 1)
        _push(stack, top + 1, mid, b, s_m, s_b, level + 1)
        top += 2
    return worst


@njit(cache=True, fastmath=False)
def _box(points, lo, hi):  # pragma: no cover - compiled
    """Per axis, the least and greatest of ``points`` ``(r, 3)``, written into ``lo`` and ``hi``."""
    for ax in range(3):
        lo[ax] = hi[ax] = points[0, ax]
        for r in range(1, points.shape[0]):
            lo[ax] = min(lo[ax], points[r, ax])
            hi[ax] = max(hi[ax], points[r, ax])


@njit(cache=True, fastmath=False)
def _support(basis):  # pragma: no cover - compiled
    """Per sample ``i`` of ``basis`` ``(orders, m, n)``, the columns ``lo[i] <= j < hi[i]`` outside
    which every order's value is exactly zero (``lo = hi = 0`` where every value is)."""
    orders, m, n = basis.shape
    lo = np.empty(m, dtype=np.int64)
    hi = np.empty(m, dtype=np.int64)
    for i in range(m):
        lo[i], hi[i] = n, 0
        for order in range(orders):
            for j in range(n):
                if basis[order, i, j] != 0.0:
                    lo[i] = min(lo[i], j)
                    hi[i] = max(hi[i], j + 1)
        if lo[i] >= hi[i]:
            lo[i], hi[i] = 0, 0
    return lo, hi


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
    limits,  # (5,) v, a, j, yaw rate, downward acceleration
    weights,  # (5,) yaw, final, time, fov, jerk
    cos_half_fov,
    fov_stretch,  # 0: the circular cone; > 0: the elliptic cone (primer_env.core.cost.fov_stretch)
    gravity,
    between,  # also test the time between samples (_depth_since); False: the samples only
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
    # Speed bounds per segment and axis, for the test between samples (_depth_since).
    slot_speeds = np.empty((n, seg_mats.shape[0], 3))
    for o in range(n):
        _segment_speeds(slot_ctrl[o], horizon, seg_mats, slot_speeds[o])
    drone_speeds = np.empty((seg_mats.shape[0], 3))
    last_clear = np.zeros(n)
    last_t = 0.0
    point = np.empty(3)
    stack = np.empty((GAP_DEPTH + 2, 5))  # _depth_since's, depth first: one sibling per level
    near = np.zeros(n, dtype=np.bool_)
    box_lo = np.empty(3)  # the candidate's control points' box
    box_hi = np.empty(3)
    # Per sample, the columns where any order's basis value is nonzero (a cubic's 4 of 10, a
    # quadratic's 3 of 9): the other terms are exact zeros, and leaving them out changes no sum.
    pos_lo, pos_hi = _support(basis_pos)
    yaw_lo, yaw_hi = _support(basis_yaw)
    scales = np.empty(4)
    worst = np.empty(3)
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
        _segment_speeds(pos, T, seg_mats, drone_speeds)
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
        for order in range(4):
            scales[order] = T**-order
        # The largest ratio to each limit: v, a, j (the peak ratio's roots are taken once, at the end)
        worst[:] = 0.0
        worst_yaw = worst_down = 0.0
        for i in range(m):
            t = T * i / (m - 1)
            for order in range(4):
                for ax in range(3):
                    acc = 0.0
                    for j in range(pos_lo[i], pos_hi[i]):
                        acc += basis_pos[order, i, j] * pos[j, ax]
                    deriv[order, ax] = acc * scales[order]
            psi = 0.0
            psi_rate = 0.0
            psi_acc = 0.0
            for j in range(yaw_lo[i], yaw_hi[i]):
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
                    worst[order - 1] = max(worst[order - 1], r)
            r = abs(psi_rate) / limits[3]
            if r > 1.0 + LIMIT_TOL:
                violation[c] += r - 1.0
            worst_yaw = max(worst_yaw, r)
            if deriv[2, 2] < 0.0:  # a multirotor cannot pull down (the expert's a_z >= -0.8 g)
                r = -deriv[2, 2] / limits[4]
                if r > 1.0 + LIMIT_TOL:
                    violation[c] += r - 1.0
                worst_down = max(worst_down, r)
            yaw_cost += quad[i] * psi_acc * psi_acc
            jerk_cost += quad[i] * (deriv[3, 0] ** 2 + deriv[3, 1] ** 2 + deriv[3, 2] ** 2)
            px, py, pz = deriv[0, 0], deriv[0, 1], deriv[0, 2]
            ex = ey = ez = 0.0
            za, zb, zc = 0.0, 0.0, 1.0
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
                _point(slot_ctrl[o], t, horizon, seg_mats, centre)
                if o < num_obstacles:
                    rx, ry, rz = centre[0] - px, centre[1] - py, centre[2] - pz
                    dist2 = rx * rx + ry * ry + rz * rz
                    if fov_stretch != 0.0:
                        up = rx * za + ry * zb + rz * zc
                        dist2 += fov_stretch * up * up
                    dist = max(np.sqrt(dist2), 1e-9)
                    f = cos_half_fov - (rx * ex + ry * ey + rz * ez) / dist
                    rate += f * f * f
                    if not near[o]:
                        continue
                collision[c] += _depth_since(
                    pos, T, drone_speeds, slot_ctrl, o, slot_speeds, slot_half, seg_mats, horizon,
                    last_t if i > 0 else -1.0, t, last_clear, px, py, pz, point, centre, stack, between,
                )  # fmt: skip
            last_t = t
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
                _point(slot_ctrl[o], t, horizon, seg_mats, centre)
                collision[c] += _depth_since(
                    pos, T, drone_speeds, slot_ctrl, o, slot_speeds, slot_half, seg_mats, horizon,
                    last_t, t, last_clear, px, py, pz, point, centre, stack, between,
                )  # fmt: skip
            last_t = t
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
        # The powers are increasing, so the power of the largest ratio is the largest power.
        peak[c] = max(
            worst[0], worst[1] ** exponents[1], worst[2] ** exponents[2], worst_yaw, np.sqrt(worst_down)
        )
    return cost, collision, violation, peak
