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
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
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
        if len(self) == 0 or (self.t_lo.min() >= t_from and self.t_hi.max() <= t_to):
            return self
        keep = (self.t_hi >= t_from) & (self.t_lo <= t_to)
        return SweptBoxes(
            np.maximum(self.t_lo[keep], t_from),
            np.minimum(self.t_hi[keep], t_to),
            self.lo[keep],
            self.hi[keep],
        )

    @staticmethod
    def concat(parts: list[SweptBoxes]) -> SweptBoxes:
        return SweptBoxes(
            np.concatenate([p.t_lo for p in parts]),
            np.concatenate([p.t_hi for p in parts]),
            np.concatenate([p.lo for p in parts]),
            np.concatenate([p.hi for p in parts]),
        )


def trajectory_boxes(traj: Trajectory, pieces: int = DEFAULT_PIECES) -> SweptBoxes:
    """Swept boxes of a trajectory over ``[t0, inf)`` (its hover tail included)."""
    cache = traj.__dict__.setdefault("_swept_boxes", {})
    if pieces in cache:
        return cache[pieces]
    pts = np.einsum("kai,ic->kac", _bezier_from_ctrl(pieces), traj.pos_ctrl)  # (k, 4, 3)
    k = len(pts)
    edges = traj.t0 + traj.duration * np.arange(k + 1) / k
    # Row k is the hover at the end point over [t_end, inf).
    t_lo, t_hi = np.empty(k + 1), np.empty(k + 1)
    t_lo[:k], t_lo[k] = edges[:-1], traj.t_end
    t_hi[:k], t_hi[k] = edges[1:], np.inf
    lo, hi = np.empty((k + 1, 3)), np.empty((k + 1, 3))
    pts.min(axis=1, out=lo[:k])
    pts.max(axis=1, out=hi[:k])
    lo[k] = hi[k] = traj.pos_ctrl[-1]
    boxes = SweptBoxes(t_lo, t_hi, lo, hi)
    cache[pieces] = boxes
    return boxes


Bounds = tuple[float, float, float, float, float, float]


def trajectory_bounds(traj: Trajectory) -> Bounds:
    """A box around a trajectory's whole flight and hover, ``(x_lo, y_lo, z_lo, x_hi, y_hi, z_hi)``.

    The control points' box: the curve lies in their convex hull. Cheap, so conflict checks
    test it before building any swept boxes.
    """
    cached = traj.__dict__.get("_bounds")
    if cached is None:
        cached = (*traj.pos_ctrl.min(axis=0).tolist(), *traj.pos_ctrl.max(axis=0).tolist())
        traj.__dict__["_bounds"] = cached
    return cached


def plan_bounds(plan: Plan) -> Bounds:
    """The union of the pieces' :func:`trajectory_bounds` (conservative for the flown windows)."""
    cached = plan.__dict__.get("_bounds")
    if cached is None:
        parts = [trajectory_bounds(p) for p in plan.pieces]
        cached = (
            *(min(b[i] for b in parts) for i in range(3)),
            *(max(b[i] for b in parts) for i in range(3, 6)),
        )
        plan.__dict__["_bounds"] = cached
    return cached


def bounds_meet(a: Bounds, b: Bounds, margin: tuple[float, float, float]) -> bool:
    """False when two bounding boxes are apart by more than ``margin`` on some axis."""
    # Written out: this runs for every received plan in every check.
    return (
        a[0] - margin[0] <= b[3]
        and b[0] <= a[3] + margin[0]
        and a[1] - margin[1] <= b[4]
        and b[1] <= a[4] + margin[1]
        and a[2] - margin[2] <= b[5]
        and b[2] <= a[5] + margin[2]
    )


@functools.cache
def _bezier_from_ctrl(pieces: int) -> FloatArray:
    """``(NUM_SEG * pieces, 4, NUM_POS_CTRL)``: Bezier points of every part from the control points."""
    mats = bezier_matrices(POS_DEGREE, NUM_SEG, pieces)
    out = np.zeros((NUM_SEG, pieces, POS_DEGREE + 1, NUM_POS_CTRL))
    for j in range(NUM_SEG):
        out[j, :, :, j : j + POS_DEGREE + 1] = mats[j]
    out = out.reshape(NUM_SEG * pieces, POS_DEGREE + 1, NUM_POS_CTRL)
    out.setflags(write=False)
    return out


def plan_boxes(plan: Plan, t_from: float = -np.inf, pieces: int = DEFAULT_PIECES) -> SweptBoxes:
    """Swept boxes of a plan from ``t_from`` on (each piece over its flown window).

    A plan is defined from its first switch time on; the boxes start there.
    """
    cache = plan.__dict__.setdefault("_swept_boxes", {})
    if pieces not in cache:
        cache[pieces] = _windowed_boxes(plan, pieces)
    boxes = cache[pieces]
    return boxes if t_from == -np.inf else boxes.clip(t_from)


def _windowed_boxes(plan: Plan, pieces: int) -> SweptBoxes:
    """Every piece's boxes clipped to its flown window, as one list.

    Equal to concatenating ``trajectory_boxes(piece).clip(start, stop)`` piece by piece, with
    the clipping done once for all pieces (fewer small array operations).
    """
    parts = [trajectory_boxes(traj, pieces) for traj in plan.pieces]
    if len(parts) == 1:
        return parts[0].clip(plan.switch_times[0])
    boxes = SweptBoxes.concat(parts)
    counts = [len(p) for p in parts]
    start = np.repeat(plan.switch_times, counts)
    stop = np.repeat([*plan.switch_times[1:], np.inf], counts)
    keep = (boxes.t_hi >= start) & (boxes.t_lo <= stop)
    return SweptBoxes(
        np.maximum(boxes.t_lo[keep], start[keep]),
        np.minimum(boxes.t_hi[keep], stop[keep]),
        boxes.lo[keep],
        boxes.hi[keep],
    )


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
    if len(a) == 0 or len(b) == 0:
        return False
    if not isinstance(margin, np.ndarray) or margin.shape != (3,):
        margin = np.broadcast_to(np.asarray(margin, float), (3,))
    # All pairs at once (the lists are short) meet in time; only those are tested in space.
    i, j = ((a.t_lo[:, None] <= b.t_hi) & (b.t_lo <= a.t_hi[:, None])).nonzero()
    if len(i) == 0:
        return False
    space = (a.lo[i] - margin <= b.hi[j]) & (b.lo[j] <= a.hi[i] + margin)
    return bool(space.all(axis=-1).any())
