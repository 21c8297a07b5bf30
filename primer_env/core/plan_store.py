"""Every plan of an episode as rows of arrays, for compiled sampling and conflict tests.

A *piece* is one trajectory: its position and yaw control points, start and duration, and its
sampling table (:func:`~primer_env.core.trajectory.sample_table`). A *row* is a plan (up to
:data:`MAX_PIECES` pieces, each flown from its window start until the next one's) or a trajectory
alone (one piece, from its start): its pieces, their window starts, its bounding box and its swept
boxes (:mod:`primer_env.core.collision`). The deconfliction builds a drone's new trajectory and
candidate plan here in one compiled call (:func:`submit_rows`), and the simulation samples rows
directly (:func:`sample_rows`); Python :class:`~primer_env.core.trajectory.Plan` objects are made
only when asked for (:meth:`PlanStore.plan`).

An episode writes rows all the time and keeps few of them; :meth:`PlanStore.compact` drops the
ones nothing refers to any more.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from primer_env.core.collision import DEFAULT_PIECES, bezier_from_ctrl, write_row
from primer_env.core.trajectory import (
    NUM_POS_CTRL,
    NUM_SEG,
    NUM_YAW_CTRL,
    Plan,
    Trajectory,
    from_action_arrays,
    sample_table,
)

FloatArray = NDArray[np.float64]
#: The most pieces a plan holds (a plan keeps the pieces still flown after the decision).
MAX_PIECES = 8
_BOXES_PER_PIECE = NUM_SEG * DEFAULT_PIECES + 1


class PlanStore:
    """The rows and pieces of one episode (see the module docstring), with room for ``rows``
    rows at first (the arrays grow as needed).

    Pieces: ``table`` ``(C, NUM_SEG, 4, 16)``, ``ctrl`` ``(C, 10, 3)``, ``yaw`` ``(C, 9)``,
    ``timing`` ``(C, 2)`` (start, duration). Rows: ``pieces`` ``(R, MAX_PIECES)`` and ``starts``
    (their window starts), ``count`` ``(R,)``, ``bounds`` ``(R, 6)`` and ``span`` ``(R, 2)`` into
    the box pool ``box_t`` ``(B, 2)``, ``box`` ``(B, 6)``.
    """

    def __init__(self, rows: int = 64) -> None:
        if rows < 1:
            raise ValueError(f"rows must be >= 1, got {rows}")
        pieces, boxes = max(1, rows // 2), 16 * rows  # a submit writes one piece and two rows
        self.bezier = bezier_from_ctrl(DEFAULT_PIECES)
        self.table = np.zeros((pieces, NUM_SEG, 4, 16))
        self.ctrl = np.zeros((pieces, NUM_POS_CTRL, 3))
        self.yaw = np.zeros((pieces, NUM_YAW_CTRL))
        self.timing = np.zeros((pieces, 2))
        self.pieces = np.zeros((rows, MAX_PIECES), dtype=np.int64)
        self.starts = np.zeros((rows, MAX_PIECES))
        self.count = np.zeros(rows, dtype=np.int64)
        self.bounds = np.zeros((rows, 6))
        self.span = np.zeros((rows, 2), dtype=np.int64)
        self.box_t = np.zeros((boxes, 2))
        self.box = np.zeros((boxes, 6))
        self.used = np.zeros(3, dtype=np.int64)  # pieces, rows, boxes written
        self._objects: dict[int, Plan] = {}

    # -- capacity --------------------------------------------------------------------------
    def reserve(self, pieces: int, rows: int) -> None:
        """Room for ``pieces`` more pieces and ``rows`` more rows of up to MAX_PIECES pieces."""
        c, r, b = self.used.tolist()
        if c + pieces > len(self.table):
            size = max(c + pieces, 2 * len(self.table))
            for name in ("table", "ctrl", "yaw", "timing"):
                setattr(self, name, _grown(getattr(self, name), size))
        if r + rows > len(self.count):
            size = max(r + rows, 2 * len(self.count))
            for name in ("pieces", "starts", "count", "bounds", "span"):
                setattr(self, name, _grown(getattr(self, name), size))
        need = b + rows * (MAX_PIECES + 1) * _BOXES_PER_PIECE
        if need > len(self.box_t):
            size = max(need, 2 * len(self.box_t))
            self.box_t, self.box = _grown(self.box_t, size), _grown(self.box, size)

    # -- from Python objects -----------------------------------------------------------------
    def add(self, item: Plan | Trajectory) -> int:
        """A row for a plan (its pieces over their windows) or a trajectory (from its start)."""
        plan = item if isinstance(item, Plan) else None
        pieces = item.pieces if plan else (item,)
        if len(pieces) > MAX_PIECES:
            raise ValueError(f"a plan holds at most {MAX_PIECES} pieces, got {len(pieces)}")
        self.reserve(len(pieces), 1)
        first = int(self.used[0])
        for k, traj in enumerate(pieces):
            c = first + k
            self.table[c], self.ctrl[c], self.yaw[c] = traj._table, traj.pos_ctrl, traj.yaw_ctrl
            self.timing[c] = traj.t0, traj.duration
        self.used[0] += len(pieces)
        row = int(self.used[1])
        self.count[row] = len(pieces)
        self.pieces[row, : len(pieces)] = np.arange(first, first + len(pieces))
        self.starts[row, : len(pieces)] = plan.switch_times if plan else (-np.inf,)
        _write_boxes(self.bezier, self.ctrl, self.timing, self.pieces, self.starts, self.count, row,
                     self.used, self.bounds, self.span, self.box_t, self.box)  # fmt: skip
        self.used[1] += 1
        if plan is not None:
            self._objects[row] = plan
        return row

    # -- to Python objects -------------------------------------------------------------------
    def plan(self, row: int) -> Plan:
        """Row ``row`` as a :class:`Plan` (made once, then kept)."""
        plan = self._objects.get(row)
        if plan is None:
            pieces = []
            for c in self.pieces[row, : self.count[row]].tolist():
                start, duration = self.timing[c]
                arrays = self.ctrl[c].copy(), self.yaw[c].copy(), float(duration), float(start)
                pieces.append(Trajectory._of(*arrays, self.table[c].copy()))
            plan = Plan(tuple(pieces), tuple(self.starts[row, : self.count[row]].tolist()))
            self._objects[row] = plan
        return plan

    def end_points(self, rows: NDArray[np.int64]) -> FloatArray:
        """Where each row's last piece ends (its hover point), ``(len(rows), 3)``."""
        last = self.pieces[rows, self.count[rows] - 1]
        return self.ctrl[last, -1]

    # -- garbage ---------------------------------------------------------------------------
    def compact(self, live: NDArray[np.int64]) -> NDArray[np.int64]:
        """Keep only the rows ``live`` (and their pieces and boxes), renumbered in order; returns
        the map from old row numbers to new ones (-1: dropped), for the caller to renumber what
        refers to rows."""
        live = np.unique(live[live >= 0])
        row_map = np.full(int(self.used[1]), -1, dtype=np.int64)
        row_map[live] = np.arange(len(live))
        _compact(live, self.used, self.table, self.ctrl, self.yaw, self.timing, self.pieces, self.starts,
                 self.count, self.bounds, self.span, self.box_t, self.box)  # fmt: skip
        self._objects = {int(row_map[r]): p for r, p in self._objects.items() if row_map[r] >= 0}
        return row_map


@njit(cache=True)
def _compact(live, used, table, ctrl, yaw, timing, pieces, starts, count, bounds, span, box_t, box) -> None:
    """:meth:`PlanStore.compact` on the arrays: pieces and boxes are renumbered in their old
    order, so every move goes down."""
    piece_map = np.full(used[0], -1, dtype=np.int64)
    for r in live:
        for q in range(count[r]):
            piece_map[pieces[r, q]] = 0
    kept = 0
    for c in range(used[0]):
        if piece_map[c] == 0:
            piece_map[c] = kept
            if kept != c:
                table[kept], ctrl[kept], yaw[kept], timing[kept] = table[c], ctrl[c], yaw[c], timing[c]
            kept += 1
    box_at = 0
    for new in range(len(live)):
        old = live[new]
        k = count[old]
        for q in range(k):
            pieces[new, q] = piece_map[pieces[old, q]]
        starts[new], count[new], bounds[new] = starts[old], k, bounds[old]
        first, boxes = span[old, 0], span[old, 1]
        for e in range(boxes):
            box_t[box_at + e], box[box_at + e] = box_t[first + e], box[first + e]
        span[new, 0], span[new, 1] = box_at, boxes
        box_at += boxes
    used[0], used[1], used[2] = kept, len(live), box_at


def _grown(arr: np.ndarray, size: int) -> np.ndarray:
    out = np.zeros((size, *arr.shape[1:]), dtype=arr.dtype)
    out[: len(arr)] = arr
    return out


@njit(cache=True)
def _write_boxes(bezier, ctrl, timing, pieces, starts, count, row, used, bounds, span, box_t, box) -> None:
    """Write row ``row``'s bounding box and swept boxes from its pieces (boxes from ``used[2]``)."""
    k = count[row]
    c_arr = np.empty((k, ctrl.shape[1], 3))
    times = np.empty((k, 3))
    for p in range(k):
        c = pieces[row, p]
        c_arr[p] = ctrl[c]
        times[p, 0], times[p, 1], times[p, 2] = timing[c, 0], timing[c, 1], starts[row, p]
    used[2] += write_row(bezier, c_arr, times, row, used[2], bounds, span, box_t, box)


@njit(cache=True)
def submit_rows(
    action, state, t_a, t_decision, committed, bezier, table_mat, start_pos, start_yaw,
    table, ctrl, yaw, timing, pieces, starts, count, used, bounds, span, box_t, box,
) -> tuple[int, int]:  # fmt: skip
    """A drone's new trajectory from ``action`` at its state at A (``state``: the raw samples
    ``(4, 4)`` there, at time ``t_a``), as a piece and a row (the check's), and its candidate
    plan (row ``committed`` until ``t_a``, then the new piece; pieces no longer flown at
    ``t_decision`` dropped) as a row. Returns ``(candidate row, check row)``."""
    c = used[0]
    pos, yaw_c, duration = from_action_arrays(action, state[0, :3], state[1, :3], state[2, :3], state[0, 3],
                                              state[1, 3], start_pos, start_yaw)  # fmt: skip
    ctrl[c], yaw[c] = pos, yaw_c
    timing[c, 0], timing[c, 1] = t_a, duration
    table[c] = sample_table(table_mat, pos, yaw_c, duration)
    used[0] += 1
    # The candidate: Plan.then of the committed plan.
    cand = used[1]
    k = 0
    n_old = count[committed]
    for p in range(n_old):
        start = starts[committed, p]
        stop = starts[committed, p + 1] if p + 1 < n_old else np.inf
        if start >= t_a:
            break
        if min(stop, t_a) >= t_decision:
            pieces[cand, k], starts[cand, k] = pieces[committed, p], start
            k += 1
    if k + 1 > pieces.shape[1]:
        raise ValueError("a candidate plan would hold more than MAX_PIECES pieces still flown")
    pieces[cand, k], starts[cand, k] = c, t_a
    count[cand] = k + 1
    _write_boxes(bezier, ctrl, timing, pieces, starts, count, cand, used, bounds, span, box_t, box)
    check = cand + 1
    pieces[check, 0], starts[check, 0], count[check] = c, -np.inf, 1
    _write_boxes(bezier, ctrl, timing, pieces, starts, count, check, used, bounds, span, box_t, box)
    used[1] += 2
    return cand, check


@njit(cache=True)
def submit_many(
    actions, states, t_a, t_decision, committed, out, bezier, table_mat, start_pos, start_yaw,
    table, ctrl, yaw, timing, pieces, starts, count, used, bounds, span, box_t, box,
) -> None:  # fmt: skip
    """:func:`submit_rows` for each of several drones (row ``k`` of each argument); ``out[k]``
    receives drone ``k``'s ``(candidate row, check row)``."""
    for k in range(len(actions)):
        out[k, 0], out[k, 1] = submit_rows(
            actions[k], states[k], t_a[k], t_decision, committed[k], bezier, table_mat, start_pos,
            start_yaw, table, ctrl, yaw, timing, pieces, starts, count, used, bounds, span, box_t, box,
        )  # fmt: skip


@njit(cache=True)
def sample_rows(table, timing, pieces, starts, count, rows, t, orders) -> np.ndarray:
    """Raw samples ``(orders, n, k, 4)`` of rows ``rows`` ``(n,)`` at times ``t`` ``(n, k)``
    (see :meth:`~primer_env.core.trajectory.Trajectory.raw_samples`), each from the piece flown
    then; ``orders`` < 4 computes only the first derivative orders."""
    n, k = t.shape
    out = np.empty((orders, n, k, 4))
    for i in range(n):
        row = rows[i]
        for j in range(k):
            tj = t[i, j]
            p = 0
            for q in range(1, count[row]):
                if tj >= starts[row, q]:
                    p = q
            c = pieces[row, p]
            t0, dur = timing[c, 0], timing[c, 1]
            tau = tj - t0
            s = min(max(tau, 0.0), dur) * (NUM_SEG / dur)
            seg = min(int(s), NUM_SEG - 1)
            u = s - seg
            uu = u * u
            powers = (1.0, u, uu, uu * u)
            moving = 1.0 if tau < dur else 0.0
            for o in range(orders):
                for col in range(4):
                    v = 0.0
                    for e in range(4):
                        v += powers[e] * table[c, seg, e, o * 4 + col]
                    out[o, i, j, col] = v if o == 0 else v * moving
    return out
