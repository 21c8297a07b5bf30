"""The trajectory shared by the environment, the experts and the student (docs/design.md#the-trajectory).

A trajectory is a pair of clamped uniform B-splines on one knot vector over ``[0, T]``: position of
degree 3 and yaw of degree 2, both with :data:`NUM_SEG` segments (10 position and 9 yaw control
points). Continuity with the current state fixes position points ``q0..q2`` (from p, v, a) and yaw
points ``y0, y1`` (from yaw, yaw rate); the end is at rest (``q7 = q8 = q9``, ``y7 = y8``). After
``T`` the trajectory holds its end point (hover).

**Action encoding** (22 numbers in ``[-1, 1]``; this module is the single home of the constants):

===========  =====================================================================
``0:15``     free position points ``q3..q7`` in frame f, row-major ``(x3, y3, z3, x4, ...)``,
             divided by :data:`POS_SCALE`
``15:21``    free yaw points ``y2..y7`` minus the current yaw, divided by :data:`YAW_SCALE`
``21``       total time: ``T = T_MIN + (a + 1) / 2 * (T_MAX - T_MIN)``
===========  =====================================================================

Frame f has its origin at the drone's (estimated) position at the planning point and is rotated
about z by the drone's yaw there.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from primer_env.core.bspline import BSpline

FloatArray = NDArray[np.float64]

NUM_SEG = 7
POS_DEGREE = 3
YAW_DEGREE = 2
NUM_POS_CTRL = NUM_SEG + POS_DEGREE  # 10
NUM_YAW_CTRL = NUM_SEG + YAW_DEGREE  # 9
FREE_POS = slice(3, 8)  # q3..q7
FREE_YAW = slice(2, 8)  # y2..y7
NUM_FREE_POS = 5
NUM_FREE_YAW = 6
ACTION_DIM = 3 * NUM_FREE_POS + NUM_FREE_YAW + 1  # 22

T_MIN = 0.3  # s; keeps derivatives finite
T_MAX = 6.0  # s; the prediction horizon
POS_SCALE = 25.0  # m
YAW_SCALE = 10.0 * np.pi  # rad

#: Observation scales (the env divides by these and clips to [-1, 1]).
VEL_SCALE = 10.0  # m/s
ACC_SCALE = 30.0  # m/s^2
YAW_RATE_SCALE = 10.0  # rad/s
GOAL_SCALE = 10.0  # m, the planning radius Ra
BOX_SCALE = 3.0  # m

_ACTION_TOL = 1e-6

# _POWER_DERIVATIVE[nu] maps power coefficients (u^0..u^3) to those of the nu-th derivative in u.
_POWER_DERIVATIVE = np.zeros((4, 4, 4))
for _nu in range(4):
    for _k in range(_nu, 4):
        _POWER_DERIVATIVE[_nu, _k - _nu, _k] = np.prod(np.arange(_k - _nu + 1, _k + 1))


@dataclass(frozen=True)
class FlatState:
    """Flat-output state of a drone: position, velocity, acceleration (world), yaw and yaw rate."""

    p: FloatArray
    v: FloatArray
    a: FloatArray
    yaw: float
    yaw_rate: float

    @staticmethod
    def at_rest(p: ArrayLike, yaw: float = 0.0) -> FlatState:
        return FlatState(np.asarray(p, float), np.zeros(3), np.zeros(3), float(yaw), 0.0)


@functools.cache
def _start_matrix(degree: int, r: int) -> FloatArray:
    """Rows k = 0..r: the k-th derivative at t = 0 of a duration-1 spline in terms of c_0..c_r."""
    n = NUM_SEG + degree
    mat = np.empty((r + 1, r + 1))
    for i in range(r + 1):
        unit = np.zeros(n)
        unit[i] = 1.0
        spline = BSpline(unit, degree, 1.0)
        for k in range(r + 1):
            mat[k, i] = spline(0.0, nu=k)[0]
    return mat


@functools.cache
def start_inverse(degree: int, r: int) -> FloatArray:
    """``(r+1, r+1)``: the first control points from ``(c(0), c'(0) T, ..., c^(r)(0) T^r)``.

    The experts use it symbolically; :func:`start_ctrl` numerically.
    """
    mat = np.linalg.inv(_start_matrix(degree, r))
    mat.setflags(write=False)
    return mat


@functools.cache
def _sample_matrix() -> FloatArray:
    """``(4, NUM_SEG, 4, 19)``: power coefficients of every derivative of both splines.

    Maps the stacked control points (10 position, then 9 yaw) of a duration-1 trajectory to the
    coefficients of ``u**k`` (k = 0..3) of the ``nu``-th derivative (nu = 0..3) in each segment.
    """
    n = NUM_POS_CTRL + NUM_YAW_CTRL
    mat = np.zeros((4, NUM_SEG, 4, n))
    for i in range(n):
        unit = np.zeros(n)
        unit[i] = 1.0
        degree, ctrl = (
            (POS_DEGREE, unit[:NUM_POS_CTRL]) if i < NUM_POS_CTRL else (YAW_DEGREE, unit[NUM_POS_CTRL:])
        )
        coeffs = np.zeros((NUM_SEG, 4))
        coeffs[:, : degree + 1] = BSpline(ctrl, degree, float(NUM_SEG)).coeffs[:, :, 0]
        mat[:, :, :, i] = np.einsum("dkl,sl->dsk", _POWER_DERIVATIVE, coeffs)
    mat.setflags(write=False)
    return mat


@functools.cache
def table_matrix() -> FloatArray:
    """:func:`_sample_matrix` laid out as ``(NUM_SEG * power * nu, 19)``: rows of :func:`sample_table`."""
    mat = _sample_matrix().transpose(1, 2, 0, 3).reshape(-1, NUM_POS_CTRL + NUM_YAW_CTRL)
    mat = np.ascontiguousarray(mat)
    mat.setflags(write=False)
    return mat


def _powers(u: FloatArray) -> FloatArray:
    """``u**0 .. u**3`` along a new last axis (filled in place: cheaper than stacking)."""
    out = np.empty((*u.shape, 4))
    out[..., 0] = 1.0
    out[..., 1] = u
    np.multiply(u, u, out=out[..., 2])
    np.multiply(out[..., 2], u, out=out[..., 3])
    return out


START_POS = start_inverse(POS_DEGREE, 2)
START_YAW = start_inverse(YAW_DEGREE, 1)


@njit(cache=True)
def sample_table(matrix, pos_ctrl, yaw_ctrl, duration) -> np.ndarray:
    """``(NUM_SEG, 4, 16)``: ``table[seg, k, nu * 4 + c]`` multiplies ``u**k`` in the ``nu``-th
    time derivative of column ``c`` (x, y, z, yaw) inside segment ``seg``.

    Segment ``seg`` of a clamped spline depends on control points ``seg .. seg + degree`` only:
    the sums skip the rest of ``matrix``'s row, whose entries are zero (the same result).
    """
    out = np.empty((NUM_SEG, 4, 16))
    inv = 1.0 / (duration / NUM_SEG)  # the chain rule from local time u to time t, per order
    scale = (1.0, inv, inv * inv, inv * inv * inv)
    npos = pos_ctrl.shape[0]
    for seg in range(NUM_SEG):
        for k in range(4):
            for nu in range(4):
                row = ((seg * 4 + k) * 4) + nu
                for c in range(4):
                    v = 0.0
                    if c < 3:
                        for i in range(seg, seg + POS_DEGREE + 1):
                            v += matrix[row, i] * pos_ctrl[i, c]
                    else:
                        for i in range(seg, seg + YAW_DEGREE + 1):
                            v += matrix[row, npos + i] * yaw_ctrl[i]
                    out[seg, k, nu * 4 + c] = v * scale[nu]
    return out


@njit(cache=True)
def from_action_arrays(a, p, v, acc, yaw0, yaw_rate, start_pos, start_yaw):
    """Control points and duration of the trajectory of action ``a`` from a flat state."""
    duration = T_MIN + (a[21] + 1.0) * 0.5 * (T_MAX - T_MIN)
    pos = np.empty((NUM_POS_CTRL, 3))
    for r in range(3):  # q0..q2 from p, v T, a T^2
        for c in range(3):
            pos[r, c] = (
                start_pos[r, 0] * p[c]
                + start_pos[r, 1] * (v[c] * duration)
                + start_pos[r, 2] * (acc[c] * duration**2)
            )
    cy, sy = np.cos(yaw0), np.sin(yaw0)
    for q in range(NUM_FREE_POS):  # q3..q7 from frame f
        x, y, z = a[3 * q] * POS_SCALE, a[3 * q + 1] * POS_SCALE, a[3 * q + 2] * POS_SCALE
        pos[3 + q, 0] = cy * x - sy * y + p[0]
        pos[3 + q, 1] = sy * x + cy * y + p[1]
        pos[3 + q, 2] = z + p[2]
    pos[8] = pos[7]
    pos[9] = pos[7]
    yaw = np.empty(NUM_YAW_CTRL)
    for r in range(2):
        yaw[r] = start_yaw[r, 0] * yaw0 + start_yaw[r, 1] * (yaw_rate * duration)
    for q in range(NUM_FREE_YAW):
        yaw[2 + q] = yaw0 + a[15 + q] * YAW_SCALE
    yaw[8] = yaw[7]
    return pos, yaw, duration


def start_ctrl(state: FlatState, duration: float) -> tuple[FloatArray, FloatArray]:
    """Control points fixed by the start state: ``q0..q2`` (3 x 3) and ``y0, y1`` (2,)."""
    pos_rhs = np.array([state.p, state.v * duration, state.a * duration**2])
    q = START_POS @ pos_rhs
    y = START_YAW @ np.array([state.yaw, state.yaw_rate * duration])
    return q, y


def duration_from_action(a: float | FloatArray) -> float | FloatArray:
    """Total time of the time entry ``a`` of an action (elementwise on arrays)."""
    return T_MIN + (a + 1.0) * 0.5 * (T_MAX - T_MIN)


def action_from_duration(duration: float | FloatArray) -> float | FloatArray:
    """Inverse of :func:`duration_from_action`."""
    return 2.0 * (duration - T_MIN) / (T_MAX - T_MIN) - 1.0


def yaw_rotation(yaw: float) -> FloatArray:
    """Rotation about z by ``yaw`` (maps frame-f coordinates to world coordinates)."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def validate_action(action: ArrayLike, name: str = "action") -> FloatArray:
    """Return ``action`` as a float array, or raise ``ValueError`` naming what is accepted."""
    arr = np.asarray(action, dtype=float)
    # Fast path for the common valid action: one reduction (a NaN or inf fails the comparison).
    if arr.shape == (ACTION_DIM,) and np.abs(arr).max() <= 1.0 + _ACTION_TOL:
        return arr
    if arr.shape != (ACTION_DIM,):
        raise ValueError(f"{name} must have shape ({ACTION_DIM},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(
            f"{name} must be finite, got non-finite entries at {np.where(~np.isfinite(arr))[0].tolist()}"
        )
    if np.any(np.abs(arr) > 1.0 + _ACTION_TOL):
        raise ValueError(f"{name} entries must lie in [-1, 1], got min {arr.min():.4g} max {arr.max():.4g}")
    return arr


def validate_actions(
    actions: Sequence[ArrayLike], name: str = "actions", labels: Sequence[Any] | None = None
) -> FloatArray:
    """:func:`validate_action` of each entry, stacked ``(k, 22)``: one check of the stack when
    every entry is valid, else the first bad entry's error, named ``name[label]`` (``labels``:
    the entries' labels, their positions by default)."""
    try:
        arr = np.array(actions, dtype=float)
    except (TypeError, ValueError):  # entries of other shapes: named one by one below
        arr = None
    if (
        arr is not None
        and arr.shape == (len(actions), ACTION_DIM)
        and np.abs(arr).max(initial=0.0) <= 1.0 + _ACTION_TOL
    ):
        return arr
    labels = range(len(actions)) if labels is None else labels
    checked = [validate_action(a, f"{name}[{label!r}]") for a, label in zip(actions, labels, strict=True)]
    return np.array(checked, dtype=float).reshape(len(actions), ACTION_DIM)


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Position and yaw B-splines over ``[t0, t0 + duration]`` (absolute sim time), hover after.

    Args:
        pos_ctrl: world-frame position control points, shape ``(10, 3)``.
        yaw_ctrl: yaw control points, shape ``(9,)``.
        duration: total time ``T`` in seconds.
        t0: absolute start time.
    """

    pos_ctrl: FloatArray
    yaw_ctrl: FloatArray
    duration: float
    t0: float = 0.0

    def __post_init__(self) -> None:
        if np.shape(self.pos_ctrl) != (NUM_POS_CTRL, 3):
            raise ValueError(f"pos_ctrl must have shape ({NUM_POS_CTRL}, 3), got {np.shape(self.pos_ctrl)}")
        if np.shape(self.yaw_ctrl) != (NUM_YAW_CTRL,):
            raise ValueError(f"yaw_ctrl must have shape ({NUM_YAW_CTRL},), got {np.shape(self.yaw_ctrl)}")
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise ValueError(f"duration must be a finite number > 0 s, got {self.duration!r}")
        if not math.isfinite(self.t0):
            raise ValueError(f"t0 must be a finite time in s, got {self.t0!r}")
        # One lookup and one batched matmul with _table give every sampled quantity.
        pos, yaw = np.asarray(self.pos_ctrl, float), np.asarray(self.yaw_ctrl, float)
        object.__setattr__(self, "_table", sample_table(table_matrix(), pos, yaw, float(self.duration)))

    @classmethod
    def _of(
        cls,
        pos_ctrl: FloatArray,
        yaw_ctrl: FloatArray,
        duration: float,
        t0: float,
        table: FloatArray | None = None,
    ) -> Trajectory:
        """A trajectory from arrays known to be valid (no checks; ``table``: its sampling table,
        when known)."""
        traj = object.__new__(cls)
        for name, value in (
            ("pos_ctrl", pos_ctrl),
            ("yaw_ctrl", yaw_ctrl),
            ("duration", duration),
            ("t0", t0),
        ):
            object.__setattr__(traj, name, value)
        if table is None:
            table = sample_table(table_matrix(), pos_ctrl, yaw_ctrl, duration)
        object.__setattr__(traj, "_table", table)
        return traj

    @functools.cached_property
    def pos(self) -> BSpline:
        """The position spline on local time ``[0, duration]``."""
        return BSpline(self.pos_ctrl, POS_DEGREE, self.duration)

    @functools.cached_property
    def yaw(self) -> BSpline:
        """The yaw spline on local time ``[0, duration]``."""
        return BSpline(self.yaw_ctrl, YAW_DEGREE, self.duration)

    @property
    def t_end(self) -> float:
        return self.t0 + self.duration

    @staticmethod
    def hover(p: ArrayLike, yaw: float, t0: float = 0.0) -> Trajectory:
        p = np.asarray(p, float)
        return Trajectory(np.tile(p, (NUM_POS_CTRL, 1)), np.full(NUM_YAW_CTRL, float(yaw)), T_MAX, t0)

    @staticmethod
    def from_action(action: ArrayLike, state: FlatState, t0: float) -> Trajectory:
        """Build the trajectory that starts at ``state`` (time ``t0``) from a normalized action."""
        a = validate_action(action)
        p, v, acc = (np.asarray(x, float) for x in (state.p, state.v, state.a))
        # q0..q2 from the state, q3..q7 free (frame f), q8 = q9 = q7 (at rest); y0, y1 from the
        # state, y2..y7 free, y8 = y7.
        args = (float(state.yaw), float(state.yaw_rate), START_POS, START_YAW)
        pos, yaw, duration = from_action_arrays(a, p, v, acc, *args)
        if not math.isfinite(t0):
            raise ValueError(f"t0 must be a finite time in s, got {t0!r}")
        return Trajectory._of(pos, yaw, duration, float(t0))

    def to_action(self, state: FlatState) -> FloatArray:
        """The normalized action of this trajectory relative to ``state`` (its frame f)."""
        free_w = self.pos_ctrl[FREE_POS]
        free_f = (free_w - state.p) @ yaw_rotation(state.yaw)
        out = np.empty(ACTION_DIM)
        out[:15] = (free_f / POS_SCALE).ravel()
        out[15:21] = (self.yaw_ctrl[FREE_YAW] - state.yaw) / YAW_SCALE
        out[21] = action_from_duration(self.duration)
        return out

    def sample(self, t: ArrayLike) -> TrajectorySamples:
        """Position, derivatives, yaw and yaw rate at absolute times ``t`` (hover after the end)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        return TrajectorySamples.from_raw(self.raw_samples(t))

    def raw_samples(self, t: FloatArray) -> FloatArray:
        """Samples as one array ``(4, len(t), 4)``: derivative order x time x (x, y, z, yaw)."""
        tau = t - self.t0
        s = np.minimum(np.maximum(tau, 0.0), self.duration) * (NUM_SEG / self.duration)
        seg = np.minimum(s.astype(np.int64), NUM_SEG - 1)
        powers = _powers(s - seg)[:, None, :]
        out = (powers @ self._table[seg])[:, 0, :].reshape(len(t), 4, 4).transpose(1, 0, 2)
        out[1:] *= (tau < self.duration)[None, :, None]  # hover after the end
        return out

    def state_at(self, t: float) -> FlatState:
        s = self.sample([t])
        return FlatState(s.p[0], s.v[0], s.a[0], float(s.yaw[0]), float(s.yaw_rate[0]))


@dataclass(frozen=True)
class TrajectorySamples:
    """Samples of a trajectory; arrays with a leading time axis."""

    p: FloatArray
    v: FloatArray
    a: FloatArray
    j: FloatArray
    yaw: FloatArray
    yaw_rate: FloatArray
    yaw_acc: FloatArray

    @staticmethod
    def from_raw(out: FloatArray) -> TrajectorySamples:
        return TrajectorySamples(
            p=out[0, :, :3],
            v=out[1, :, :3],
            a=out[2, :, :3],
            j=out[3, :, :3],
            yaw=out[0, :, 3],
            yaw_rate=out[1, :, 3],
            yaw_acc=out[2, :, 3],
        )


@dataclass(frozen=True, eq=False)
class Plan:
    """A committed plan: trajectory ``pieces[i]`` is flown from ``switch_times[i]`` on.

    Robust MADER commits a new trajectory from the replanning point A while the old one is still
    flown until A; a plan is that concatenation, ending in a hover at the last piece's end point.
    """

    pieces: tuple[Trajectory, ...]
    switch_times: tuple[float, ...]

    @staticmethod
    def single(traj: Trajectory) -> Plan:
        return Plan((traj,), (traj.t0,))

    def then(self, traj: Trajectory, t_switch: float, keep_after: float) -> Plan:
        """This plan until ``t_switch``, then ``traj``; pieces that end before ``keep_after`` drop."""
        pieces, switches = [], []
        nxt = [*self.switch_times[1:], np.inf]
        for piece, start, stop in zip(self.pieces, self.switch_times, nxt, strict=True):
            if start >= t_switch:
                break
            if min(stop, t_switch) >= keep_after:
                pieces.append(piece)
                switches.append(start)
        return Plan((*pieces, traj), (*switches, t_switch))

    @property
    def last(self) -> Trajectory:
        return self.pieces[-1]

    def piece_windows(self) -> list[tuple[Trajectory, float, float]]:
        """Each piece with the absolute time window in which it is flown."""
        nxt = [*self.switch_times[1:], np.inf]
        return list(zip(self.pieces, self.switch_times, nxt, strict=True))

    def sample(self, t: ArrayLike) -> TrajectorySamples:
        """Samples at absolute times ``t``, each from the piece flown at that time."""
        return TrajectorySamples.from_raw(self.raw_samples(np.atleast_1d(np.asarray(t, float))))

    def raw_samples(self, t: FloatArray) -> FloatArray:
        """Like :meth:`Trajectory.raw_samples`, piece by piece."""
        if len(self.pieces) == 1 or len(t) == 0:
            return self.pieces[0].raw_samples(t)
        idx = np.searchsorted(np.asarray(self.switch_times), t, side="right") - 1
        idx = np.maximum(idx, 0)
        if idx[0] == idx[-1] and np.all(idx == idx[0]):
            return self.pieces[idx[0]].raw_samples(t)
        out = np.empty((4, len(t), 4))
        for i in np.unique(idx):
            sel = idx == i
            out[:, sel] = self.pieces[i].raw_samples(t[sel])
        return out

    def state_at(self, t: float) -> FlatState:
        s = self.sample([t])
        return FlatState(s.p[0], s.v[0], s.a[0], float(s.yaw[0]), float(s.yaw_rate[0]))
