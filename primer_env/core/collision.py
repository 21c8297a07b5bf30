"""Conservative conflict tests between trajectories and moving boxes.

Everything is reduced to *swept boxes*: a list of time intervals, each with an axis-aligned box that
is guaranteed to contain the moving centre point during that interval.

- A B-spline trajectory is split into sub-intervals of its segments; each part lies in the convex
  hull of its Bernstein (Bezier) points, hence in their bounding box.
- A trefoil obstacle moves at most ``speed_bound`` per axis, so over ``[ta, tb]`` it stays within
  ``(p(ta) + p(tb)) / 2 +- speed_bound (tb - ta) / 2``.
- After its end a trajectory hovers: a zero-size box over ``[t_end, inf)``.

Two swept-box lists *conflict* when some pair of boxes overlaps in time (closed intervals) and, after
inflation by ``margin`` per axis, in space. The test never misses a real overlap of the inflated
centres (it may report false conflicts: it is conservative).

The deconfliction keeps the boxes of every plan it has seen as rows of arrays
(:mod:`primer_env.core.plan_store`, written by :func:`write_row`) and tests rows with the compiled
:func:`bounds_meet` (their bounding boxes, a cheap first test) and :func:`boxes_meet`;
:func:`plan_boxes`, :func:`trajectory_boxes` and :func:`conflict` give the same boxes and test as
:class:`SweptBoxes`, for use from Python.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from primer_env.core.bspline import bezier_matrices
from primer_env.core.obstacles import TrefoilObstacles
from primer_env.core.trajectory import NUM_POS_CTRL, NUM_SEG, POS_DEGREE, Plan, Trajectory

FloatArray = NDArray[np.float64]

#: Sub-intervals per B-spline segment used for the hulls (tighter hulls, more boxes).
DEFAULT_PIECES = 2


@dataclass(frozen=True, eq=False)
class SweptBoxes:
    """``k`` time intervals ``[t_lo, t_hi]``, each with a box ``[lo, hi]`` (shapes ``(k,)``, ``(k, 3)``)."""

    t_lo: FloatArray
    t_hi: FloatArray
    lo: FloatArray
    hi: FloatArray

    def __len__(self) -> int:
        return len(self.t_lo)

    def clip(self, t_from: float, t_to: float = np.inf) -> SweptBoxes:
        """Boxes whose interval meets ``[t_from, t_to]``, their intervals cut to it."""
        keep = (self.t_hi >= t_from) & (self.t_lo <= t_to)
        return SweptBoxes(
            np.maximum(self.t_lo[keep], t_from),
            np.minimum(self.t_hi[keep], t_to),
            self.lo[keep],
            self.hi[keep],
        )


@functools.cache
def bezier_from_ctrl(pieces: int) -> FloatArray:
    """``(NUM_SEG * pieces, 4, NUM_POS_CTRL)``: Bezier points of every part from the control points."""
    mats = bezier_matrices(POS_DEGREE, NUM_SEG, pieces)
    out = np.zeros((NUM_SEG, pieces, POS_DEGREE + 1, NUM_POS_CTRL))
    for j in range(NUM_SEG):
        out[j, :, :, j : j + POS_DEGREE + 1] = mats[j]
    out = out.reshape(NUM_SEG * pieces, POS_DEGREE + 1, NUM_POS_CTRL)
    out.setflags(write=False)
    return out


@njit(cache=True)
def write_row(bezier, ctrl, times, row, first, bounds, span, box_t, box) -> int:
    """Write row ``row`` (its bounding box, and its boxes from pool index ``first``) for the
    pieces ``ctrl`` ``(p, 10, 3)``; ``times[p]``: piece ``p``'s start, duration and the start of
    its flown window, which lasts until the next piece's. Returns the boxes written."""
    parts = bezier.shape[0]
    for k in range(3):
        bounds[row, k] = np.inf
        bounds[row, k + 3] = -np.inf
    count = 0
    last = ctrl.shape[1] - 1
    for p in range(len(ctrl)):
        t0, duration, start = times[p, 0], times[p, 1], times[p, 2]
        stop = times[p + 1, 2] if p + 1 < len(ctrl) else np.inf
        for c in range(ctrl.shape[1]):
            for k in range(3):
                bounds[row, k] = min(bounds[row, k], ctrl[p, c, k])
                bounds[row, k + 3] = max(bounds[row, k + 3], ctrl[p, c, k])
        for part in range(parts + 1):  # the last part: the hover over [t_end, inf)
            if part < parts:
                t_lo = t0 + duration * part / parts
                t_hi = t0 + duration * (part + 1) / parts
            else:
                t_lo, t_hi = t0 + duration, np.inf
            if not (t_hi >= start and t_lo <= stop):
                continue
            b = first + count
            box_t[b, 0], box_t[b, 1] = max(t_lo, start), min(t_hi, stop)
            for k in range(3):
                if part == parts:
                    box[b, k] = box[b, k + 3] = ctrl[p, last, k]
                    continue
                lo, hi = np.inf, -np.inf
                seg = part * NUM_SEG // parts  # a part of segment seg depends on points seg .. seg + 3
                for a in range(bezier.shape[1]):
                    v = 0.0
                    for i in range(seg, seg + POS_DEGREE + 1):
                        v += bezier[part, a, i] * ctrl[p, i, k]
                    lo, hi = min(lo, v), max(hi, v)
                box[b, k], box[b, k + 3] = lo, hi
            count += 1
    span[row, 0], span[row, 1] = first, count
    return count


@njit(cache=True)
def bounds_meet(bounds, a, b, margin) -> bool:
    """Whether rows ``a`` and ``b`` have bounding boxes within ``margin`` on every axis."""
    # Without branches: one basic block, so that the reference counts of the arguments can be
    # pruned where the test is inlined (it runs for every pair of plans the deconfliction tests).
    x = (bounds[a, 0] - margin[0] <= bounds[b, 3]) & (bounds[b, 0] <= bounds[a, 3] + margin[0])
    y = (bounds[a, 1] - margin[1] <= bounds[b, 4]) & (bounds[b, 1] <= bounds[a, 4] + margin[1])
    z = (bounds[a, 2] - margin[2] <= bounds[b, 5]) & (bounds[b, 2] <= bounds[a, 5] + margin[2])
    return x & y & z


@njit(cache=True)
def boxes_meet(span, box_t, box, a, b, margin) -> bool:
    """Whether a swept box of row ``a`` and one of row ``b`` meet in time and, inflated by
    ``margin`` per axis, in space.

    A row's boxes come in time order (both ends non-decreasing: the parts of consecutive windows),
    so a sweep visits only the pairs that meet in time.
    """
    j0, b_end = span[b, 0], span[b, 0] + span[b, 1]
    for i in range(span[a, 0], span[a, 0] + span[a, 1]):
        while j0 < b_end and box_t[j0, 1] < box_t[i, 0]:  # ends before box i starts, as all later i
            j0 += 1
        j = j0
        while j < b_end and box_t[j, 0] <= box_t[i, 1]:
            if box_t[i, 0] <= box_t[j, 1]:
                hit = True
                for k in range(3):
                    if not (
                        box[i, k] - margin[k] <= box[j, k + 3] and box[j, k] <= box[i, k + 3] + margin[k]
                    ):
                        hit = False
                        break
                if hit:
                    return True
            j += 1
    return False


@njit(cache=True)
def box_overlaps(drones, obstacles, reach, with_obstacles, hit) -> int:
    """Overlaps of the drones' boxes ``drones`` ``(k, n, 3)`` (centres) with each other and with
    the obstacles' ``(k, m, 3)`` at each of ``k`` instants: boxes ``i``, ``j`` overlap when their
    centres are closer than ``reach[j]`` on every axis (``reach`` ``(n + m, 3)``: the drones', then
    the obstacles'). Fills ``with_obstacles`` ``(k, n, m)`` and ``hit`` ``(n,)`` (overlapped
    anything); returns the drone pairs in overlap, each pair once per instant."""
    k, n = drones.shape[0], drones.shape[1]
    pairs = 0
    for t in range(k):
        for i in range(n):
            for j in range(n + obstacles.shape[1]):
                if j == i:
                    continue
                other = drones[t, j] if j < n else obstacles[t, j - n]
                near = True
                for a in range(3):
                    if not abs(drones[t, i, a] - other[a]) < reach[j, a]:
                        near = False
                        break
                if near:
                    hit[i] = True
                    if j >= n:
                        with_obstacles[t, i, j - n] = True
                    elif j > i:
                        pairs += 1
    return pairs


def trajectory_boxes(traj: Trajectory, pieces: int = DEFAULT_PIECES) -> SweptBoxes:
    """Swept boxes of a trajectory over ``[t0, inf)`` (its hover tail included)."""
    return _boxes((traj,), (-np.inf,), pieces)


def plan_boxes(plan: Plan, pieces: int = DEFAULT_PIECES) -> SweptBoxes:
    """Swept boxes of a plan, each piece over its flown window (from its first switch time on)."""
    return _boxes(plan.pieces, plan.switch_times, pieces)


def _boxes(trajs: tuple[Trajectory, ...], starts: tuple[float, ...], pieces: int) -> SweptBoxes:
    bezier = bezier_from_ctrl(pieces)
    ctrl = np.array([p.pos_ctrl for p in trajs])
    times = np.array([[p.t0, p.duration, start] for p, start in zip(trajs, starts, strict=True)])
    most = len(trajs) * (len(bezier) + 1)
    box_t, box = np.empty((most, 2)), np.empty((most, 6))
    k = write_row(bezier, ctrl, times, 0, 0, np.empty((1, 6)), np.empty((1, 2), np.int64), box_t, box)
    return SweptBoxes(box_t[:k, 0].copy(), box_t[:k, 1].copy(), box[:k, :3].copy(), box[:k, 3:].copy())


def obstacle_boxes(
    obstacles: TrefoilObstacles, index: int, t0: float, t1: float, dt: float = 0.1
) -> SweptBoxes:
    """Swept boxes of obstacle ``index``'s centre over ``[t0, t1]`` in steps of ``dt``."""
    n = max(1, int(np.ceil((t1 - t0) / dt)))
    edges = np.linspace(t0, t1, n + 1)
    pos = obstacles.position(edges)[:, index]
    mid = 0.5 * (pos[:-1] + pos[1:])
    half = obstacles.speed_bound()[index] * (np.diff(edges)[:, None] / 2.0)
    return SweptBoxes(edges[:-1], edges[1:], mid - half, mid + half)


def conflict(a: SweptBoxes, b: SweptBoxes, margin: ArrayLike) -> bool:
    """True when some box of ``a`` and some box of ``b`` meet in time and, inflated, in space.

    ``margin`` (scalar or per axis) is the centre-to-centre clearance that counts as a collision:
    for boxes of full sizes ``s1, s2`` and position uncertainties ``e1, e2`` it is
    ``(s1 + s2) / 2 + e1 + e2``.
    """
    margin = np.broadcast_to(np.asarray(margin, float), (3,)).copy()
    box_t = np.concatenate([np.stack([a.t_lo, a.t_hi], 1), np.stack([b.t_lo, b.t_hi], 1)]).reshape(-1, 2)
    box = np.concatenate([np.concatenate([a.lo, a.hi], 1), np.concatenate([b.lo, b.hi], 1)]).reshape(-1, 6)
    span = np.array([[0, len(a)], [len(a), len(b)]], dtype=np.int64)
    return bool(boxes_meet(span, box_t, box, 0, 1, margin))
