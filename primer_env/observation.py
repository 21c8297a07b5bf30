"""Encoding of one drone's observation (docs/design.md#the-observation), and the matching Gymnasium space.

All entries are divided by the scales in :mod:`primer_env.core.trajectory` and clipped to
``[-1, 1]`` (a wild trajectory can exceed the scales; the raw values are in the infos/metrics).

``own`` (11): velocity (3), acceleration (3), yaw rate (1) in frame f, goal in frame f clipped to
    :data:`~primer_env.core.trajectory.GOAL_SCALE` (3), decision-due flag (1).
``obstacles`` (max_obstacles x 33) and ``agents`` (max_agents x 33): per slot the 10 control
    points (row-major ``x0, y0, z0, x1, ...``) of a cubic clamped B-spline with 7 segments fitted by
    least squares to the predicted centre over the next :data:`HORIZON` seconds, in frame f, divided
    by ``POS_SCALE``; then the box's full edge lengths divided by ``BOX_SCALE``. Slots are sorted
    nearest first (distance at the planning time); unused slots are zero.
``obstacles_mask`` / ``agents_mask``: 1 for a filled slot, 0 for padding.
"""

from __future__ import annotations

import functools

import numpy as np
from gymnasium import spaces
from numba import njit
from numpy.typing import NDArray

from primer_env.core.bspline import BSpline
from primer_env.core.perception import predict_track
from primer_env.core.plan_store import sample_rows
from primer_env.core.trajectory import (
    ACC_SCALE,
    BOX_SCALE,
    GOAL_SCALE,
    NUM_POS_CTRL,
    POS_DEGREE,
    POS_SCALE,
    T_MAX,
    VEL_SCALE,
    YAW_RATE_SCALE,
)

FloatArray = NDArray[np.float64]
OWN_DIM = 11
#: The keys of one drone's observation.
OBS_KEYS = ("own", "obstacles", "obstacles_mask", "agents", "agents_mask")
SLOT_DIM = 3 * NUM_POS_CTRL + 3  # 33
HORIZON = T_MAX
NUM_FIT_SAMPLES = 20
#: Sample times (relative to the planning time) at which predictions are fitted.
FIT_TIMES = np.linspace(0.0, HORIZON, NUM_FIT_SAMPLES)


@functools.cache
def fit_matrix() -> FloatArray:
    """Least-squares map from the 20 samples to the 10 control points."""
    unit = np.eye(NUM_POS_CTRL)
    basis = np.stack([BSpline(unit[i], POS_DEGREE, HORIZON)(FIT_TIMES) for i in range(NUM_POS_CTRL)], axis=1)
    mat = np.linalg.pinv(basis)
    mat.setflags(write=False)
    return mat


def fit_ctrl(samples: FloatArray) -> FloatArray:
    """Control points ``(..., 10, 3)`` fitted to centre samples ``(..., 20, 3)`` at :data:`FIT_TIMES`."""
    return np.matmul(fit_matrix(), samples)


@njit(cache=True)
def _fit_into(fit, samples, out) -> None:
    """:func:`fit_ctrl` of one entry: ``out`` ``(10, 3)`` from ``samples`` ``(len(FIT_TIMES), 3)``."""
    for c in range(fit.shape[0]):
        for k in range(3):
            total = 0.0
            for s in range(fit.shape[1]):
                total += fit[c, s] * samples[s, k]
            out[c, k] = total


@njit(cache=True)
def fit_held(seq, held, t_a, fit, times, table, timing, pieces, starts, count, ctrl, valid, first) -> None:
    """The entries of the plans the drones hold: ``held`` ``(n, n)`` the plan row drone ``i``
    holds from drone ``j`` where ``seq[i, j] >= 0`` (else none), sampled at drone ``i``'s
    ``t_a[i] + times`` and fitted (``fit``: :func:`fit_matrix`) into ``ctrl[i, first + j]``,
    ``valid[i, first + j]``. Drones mostly share A and hold the same plans: each (plan, A) pair
    is sampled and fitted once."""
    n = held.shape[0]
    users_i = np.empty(n * n, dtype=np.int64)
    users_j = np.empty(n * n, dtype=np.int64)
    keys = np.empty(n * n)
    e = 0
    for i in range(n):
        for j in range(n):
            if seq[i, j] >= 0:
                users_i[e], users_j[e] = i, j
                keys[e] = held[i, j]
                e += 1
    if e == 0:
        return
    order = np.argsort(keys[:e], kind="mergesort")  # by plan: a plan's users come together
    nt = len(times)
    sampled = np.empty((1, nt))
    # The fits of the current plan at the A times met so far (few: due drones share theirs).
    seen_t = np.empty(8)
    seen_ctrl = np.empty((8, NUM_POS_CTRL, 3))
    seen, last_row = 0, -1
    for q in range(e):
        u = order[q]
        i, j = users_i[u], users_j[u]
        row, t = held[i, j], t_a[i]
        if row != last_row:
            seen, last_row = 0, row
        slot = -1
        for w in range(seen):
            if seen_t[w] == t:
                slot = w
                break
        if slot < 0:
            slot = seen if seen < len(seen_t) else len(seen_t) - 1
            sampled[0, :] = t + times
            pos = sample_rows(table, timing, pieces, starts, count, np.array([row]), sampled, 1)
            _fit_into(fit, pos[0, 0, :, :3], seen_ctrl[slot])
            seen_t[slot] = t
            seen = min(seen + 1, len(seen_t))
        for a in range(NUM_POS_CTRL):  # value by value: row views cost reference counting
            for k in range(3):
                ctrl[i, first + j, a, k] = seen_ctrl[slot, a, k]
        valid[i, first + j] = True


def decode_ctrl(slot: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Inverse of the slot encoding: control points in frame f ``(10, 3)`` and box size ``(3,)``.

    Works on a stack of slots too: ``(..., 33)`` gives ``(..., 10, 3)`` and ``(..., 3)``.
    """
    slot = np.asarray(slot, float)
    ctrl = slot[..., :30].reshape((*slot.shape[:-1], NUM_POS_CTRL, 3))
    return ctrl * POS_SCALE, slot[..., 30:33] * BOX_SCALE


def observation_space(max_obstacles: int, max_agents: int) -> spaces.Dict:
    def box(*shape: int, low: float = -1.0) -> spaces.Box:
        return spaces.Box(low, 1.0, shape=shape, dtype=np.float32)

    return spaces.Dict(
        {
            "own": box(OWN_DIM),
            "obstacles": box(max_obstacles, SLOT_DIM),
            "obstacles_mask": box(max_obstacles, low=0.0),
            "agents": box(max_agents, SLOT_DIM),
            "agents_mask": box(max_agents, low=0.0),
        }
    )


def yaw_rotations(yaw: FloatArray) -> FloatArray:
    """Rotations about z, shape ``(n, 3, 3)`` (frame f to world)."""
    yaw = np.asarray(yaw, float).reshape(-1)
    c, s = np.cos(yaw), np.sin(yaw)
    rot = np.zeros((len(yaw), 3, 3))
    rot[:, 0, 0] = rot[:, 1, 1] = c
    rot[:, 0, 1] = -s
    rot[:, 1, 0] = s
    rot[:, 2, 2] = 1.0
    return rot


def encode_own(
    p: FloatArray,
    v: FloatArray,
    a: FloatArray,
    yaw: FloatArray,
    yaw_rate: FloatArray,
    goal: FloatArray,
    due: FloatArray,
    rot: FloatArray | None = None,
) -> FloatArray:
    """The ``own`` entries of ``n`` drones from their states at A: shape ``(n, 11)``.

    ``rot`` is ``yaw_rotations(yaw)`` when the caller already has it.
    """
    if rot is None:
        rot = yaw_rotations(yaw)
    own = np.empty((len(p), OWN_DIM))
    f64 = np.float64
    args = (np.ascontiguousarray(x, f64) for x in (p, v, a, yaw_rate, goal, due, rot))
    _encode_own(*args, own)
    return own


@njit(cache=True)
def _encode_own(p, v, a, yaw_rate, goal, due, rot, own) -> None:
    for i in range(len(p)):
        # v, a and the goal offset into frame f (rows times R).
        g = np.empty(3)
        for k in range(3):
            lv = v[i, 0] * rot[i, 0, k] + v[i, 1] * rot[i, 1, k] + v[i, 2] * rot[i, 2, k]
            la = a[i, 0] * rot[i, 0, k] + a[i, 1] * rot[i, 1, k] + a[i, 2] * rot[i, 2, k]
            d0, d1, d2 = goal[i, 0] - p[i, 0], goal[i, 1] - p[i, 1], goal[i, 2] - p[i, 2]
            g[k] = d0 * rot[i, 0, k] + d1 * rot[i, 1, k] + d2 * rot[i, 2, k]
            own[i, k] = lv / VEL_SCALE
            own[i, 3 + k] = la / ACC_SCALE
        dist = np.sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2])
        scale = min(1.0, GOAL_SCALE / max(dist, 1e-12)) / GOAL_SCALE
        own[i, 6] = yaw_rate[i] / YAW_RATE_SCALE
        for k in range(3):
            own[i, 7 + k] = g[k] * scale
        own[i, 10] = due[i]
        for c in range(OWN_DIM):
            own[i, c] = min(max(own[i, c], -1.0), 1.0)


@njit(cache=True)
def fit_predictions(
    t_now, t_a, times, fit, t_last, shared_t_last, coeffs, shared_coeffs, forget_after, extrapolate,
    ctrl, valid, age,
) -> None:  # fmt: skip
    """The obstacle entries from perception's tracks (see
    :meth:`~primer_env.core.perception.Perception.predict_all`): each drone's prediction of each
    obstacle at its ``t_a + times``, fitted (``fit``) into ``ctrl[:, o]``, with ``valid[:, o]`` and
    ``age`` (the time since the detection it rests on; 0 where unknown)."""
    n, no, nt = t_last.shape[0], t_last.shape[1], len(times)
    pos = np.empty((nt, 3))
    for i in range(n):
        for o in range(no):
            tracks = (t_last, shared_t_last, coeffs, shared_coeffs, forget_after, extrapolate, pos)
            known, age[i, o] = predict_track(i, o, t_now, t_a[i], times, *tracks)
            valid[i, o] = known
            if not known:
                ctrl[i, o] = 0.0
                continue
            _fit_into(fit, pos, ctrl[i, o])


def encode_slots(
    ctrl: FloatArray,
    valid: NDArray[np.bool_],
    sizes: FloatArray,
    p: FloatArray,
    yaw: FloatArray,
    max_slots: int,
    what: str,
    rot: FloatArray | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Encode fitted trajectories into padded, nearest-first slots for ``n`` drones at once.

    Args:
        ctrl: world-frame control points fitted with :func:`fit_ctrl`, ``(n, k, 10, 3)``.
        valid: which of the ``k`` entries each drone knows, ``(n, k)``.
        sizes: box sizes, ``(n, k, 3)``.
        p, yaw: each drone's position and yaw at A (the origin and rotation of its frame f).
        max_slots: slots in the observation; more valid entries raise ``ValueError``.
        what: name of the entries, for the error message.
        rot: ``yaw_rotations(yaw)``, when the caller already has it.

    Returns:
        ``slots`` ``(n, max_slots, 33)`` and ``mask`` ``(n, max_slots)``. Entries are sorted by
        the distance from A of their (fitted) position at the planning time, nearest first.
    """
    if rot is None:
        rot = yaw_rotations(yaw)
    return encode_slot_groups(ctrl, valid, sizes, p, rot, [(valid.shape[1], max_slots, what)])[0]


#: Slot sort resolution (m): entries whose distances agree to this sort by their index.
TIE_DISTANCE = 1e-9


def encode_slot_groups(
    ctrl: FloatArray,
    valid: NDArray[np.bool_],
    sizes: FloatArray,
    p: FloatArray,
    rot: FloatArray,
    groups: list[tuple[int, int, str]],
) -> list[tuple[FloatArray, FloatArray]]:
    """:func:`encode_slots` for consecutive groups of the ``k`` entries (obstacles, then agents).

    ``groups`` holds ``(count, max_slots, what)`` per group, in order; the counts sum to ``k``.
    Each group is sorted and padded on its own, as :func:`encode_slots` would; all groups are
    encoded in one compiled call. Returns ``(slots, mask)`` per group.
    """
    n = len(valid)
    out, first = [], 0
    for count, max_slots, what in groups:
        most = int(valid[:, first : first + count].sum(axis=1).max()) if count and n else 0
        if most > max_slots:
            raise ValueError(f"{most} {what} do not fit in {max_slots} observation slots")
        slots, mask = np.zeros((n, max_slots, SLOT_DIM)), np.zeros((n, max_slots))
        if most:
            used = min(max_slots, count)
            args = (np.ascontiguousarray(ctrl, float), valid, np.ascontiguousarray(sizes, float))
            _encode_group(
                *args, np.asarray(p, float), np.asarray(rot, float), first, count, used, slots, mask
            )
        out.append((slots, mask))
        first += count
    return out


@njit(cache=True)
def _encode_group(ctrl, valid, sizes, p, rot, first, count, used, slots, mask) -> None:
    """Fill ``slots``/``mask`` of the group of entries ``first .. first + count`` for every drone:
    its ``used`` nearest entries (see :func:`encode_slots`), invalid ones as zeros."""
    dist = np.empty(count)
    for i in range(len(valid)):
        for e in range(count):
            if valid[i, first + e]:
                total = 0.0
                for k in range(3):
                    d = ctrl[i, first + e, 0, k] - p[i, k]
                    total += d * d
                # Distances within TIE_DISTANCE sort by entry index (see TIE_DISTANCE).
                dist[e] = np.round(np.sqrt(total) / TIE_DISTANCE)
            else:
                dist[e] = np.inf
        order = np.argsort(dist, kind="mergesort")  # stable
        for slot in range(used):
            e = first + order[slot]
            keep = 1.0 if valid[i, e] else 0.0
            factor, box_factor = keep / POS_SCALE, keep / BOX_SCALE
            for c in range(NUM_POS_CTRL):
                for k in range(3):
                    local = 0.0
                    for j in range(3):
                        local += (ctrl[i, e, c, j] - p[i, j]) * rot[i, j, k]
                    slots[i, slot, 3 * c + k] = min(max(local * factor, -1.0), 1.0)
            for k in range(3):
                slots[i, slot, 3 * NUM_POS_CTRL + k] = min(max(sizes[i, e, k] * box_factor, -1.0), 1.0)
            mask[i, slot] = keep
