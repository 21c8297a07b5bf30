"""A jerk-regularized repair of proposed trajectories: the student's imitation error, denoised.

A learned planner's free control points carry an error of a few centimetres to decimetres. On a
long trajectory that is harmless; on the short ones of a final approach (0.7-1.2 s, knots 0.1-0.2 s
apart) it turns into jerk many times the limit, because jerk is a third difference of the control
points divided by the knot spacing cubed. The time-stretch repair of :func:`experts.selection.select`
then slows such a candidate down by the cube root of that excess, and the drone creeps to its goal
(measured on the shipped policy: 2.8 s from 2 m to 0.5 m from the goal, against PARM*'s 0.7 s).

:func:`smoothed` moves each candidate's free position control points ``q`` (frame f, 5 x 3) to

    argmin  |q - q_hat|^2 / SIGMA^2  +  weight * mean over samples of |j(t)|^2 / j_max^2

with the start state (``q0..q2``, from the observed velocity and acceleration) and the end at rest
held as the encoding holds them. The problem is quadratic with the same 5 x 5 matrix for the three
axes, ``I + c G`` with ``G = Jᵀ J`` the jerk Gram matrix of a duration-1 spline and
``c = weight SIGMA^2 / (N T^6 j_max^2)``; one eigendecomposition of ``G`` solves it for every
candidate and duration at once. Yaw and the total time are unchanged. The selection then scores
the repaired candidates like any others (a long trajectory, where ``c`` is tiny, is left nearly as
it was). Offering both the originals and the repaired versions was tried too: it scored 12
candidates instead of 6 (+0.1 ms) and did worse (mean cost 30.9 against 28.1 on the shipped
policy's 20 test episodes), though with fewer limit violations in flight (0.42 % of samples against
1.0 %).
"""

from __future__ import annotations

import functools

import numpy as np
from numpy.typing import NDArray

from primer_env.core.bspline import BSpline
from primer_env.core.trajectory import (
    ACC_SCALE,
    NUM_FREE_POS,
    NUM_POS_CTRL,
    POS_DEGREE,
    POS_SCALE,
    VEL_SCALE,
    duration_from_action,
    start_inverse,
)

FloatArray = NDArray[np.float64]
#: Scale of the student's control-point error the fit may move a point by at no cost (m).
SIGMA = 0.1
#: Samples of the jerk term over the trajectory.
NUM_SAMPLES = 25


@functools.cache
def _jerk_system() -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """``eigenvalues, eigenvectors`` of ``G``, the free points' jerk map ``J_free (N, 5)`` and
    the start points' ``J_start (N, 3)``, for a duration-1 spline at ``NUM_SAMPLES`` times."""
    u, unit = np.linspace(0.0, 1.0, NUM_SAMPLES), np.eye(NUM_POS_CTRL)
    jerk = np.stack([BSpline(unit[i], POS_DEGREE, 1.0)(u, 3) for i in range(NUM_POS_CTRL)], axis=1)
    embed = np.zeros((NUM_POS_CTRL, NUM_FREE_POS))
    embed[3:8] = np.eye(NUM_FREE_POS)
    embed[8:, -1] = 1.0  # q8 = q9 = q7: at rest at the end
    j_free, j_start = jerk @ embed, jerk[:, :3]
    lam, vec = np.linalg.eigh(j_free.T @ j_free)
    for arr in (lam, vec, j_free, j_start):
        arr.setflags(write=False)
    return lam, vec, j_free, j_start


def smoothed(obs: dict, actions: FloatArray, weight: float, j_max: float) -> FloatArray:
    """``actions`` ``(k, 22)`` with their free position points pulled toward lower jerk.

    ``weight`` trades jerk against the change of the points (see the module docstring); ``0``
    returns a copy. ``j_max`` is the jerk limit (m/s^3). The results are clipped to [-1, 1].
    """
    if not (np.isfinite(weight) and weight >= 0):
        raise ValueError(f"weight must be a finite number >= 0, got {weight}")
    if not j_max > 0:
        raise ValueError(f"j_max must be > 0 m/s^3, got {j_max}")
    out = np.array(actions, dtype=float)
    if weight == 0.0:
        return out
    lam, vec, j_free, j_start = _jerk_system()
    v0 = np.asarray(obs["own"][0:3], float) * VEL_SCALE
    a0 = np.asarray(obs["own"][3:6], float) * ACC_SCALE
    duration = duration_from_action(out[:, 21])  # (k,)
    # q0..q2 relative to the start position, frame f: (k, 3 points, 3 axes).
    rhs = np.stack([np.zeros((len(out), 3)), duration[:, None] * v0, duration[:, None] ** 2 * a0], axis=1)
    q_start = start_inverse(POS_DEGREE, 2) @ rhs
    c = weight * SIGMA**2 / (len(j_free) * duration**6 * j_max**2)  # (k,)
    q_hat = out[:, :15].reshape(-1, NUM_FREE_POS, 3) * POS_SCALE
    target = q_hat - c[:, None, None] * (j_free.T @ (j_start @ q_start))
    # (I + c G)^-1 = V diag(1 / (1 + c lam)) V^T
    scale = 1.0 / (1.0 + c[:, None] * lam[None, :])  # (k, 5)
    q = vec @ (scale[:, :, None] * (vec.T @ target))
    out[:, :15] = np.clip(q.reshape(-1, 15) / POS_SCALE, -1.0, 1.0)
    return out
