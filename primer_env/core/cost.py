"""The trajectory cost of the experts (docs/design.md#the-experts-parm-and-parm), in NumPy.

    J = c_jerk * int |j|^2 + c_yaw * int yaw''^2 + c_final * |p(T) - G|^2 + c_time * T
        + c_fov * sum_i int f_i(t)^3 dt,        f_i = cos(fov_x / 2) - cos(angle to obstacle i)

``f_i`` is negative while obstacle ``i`` is inside the cone of half-angle ``fov_x / 2`` around the
camera axis, so the cubed term rewards keeping obstacles centred and penalizes losing them. It is
summed over every obstacle (the paper's multi-obstacle term). The environment's metrics evaluate
this cost on the executed trajectory; the experts minimize its symbolic twin.

An expert may instead measure the angle in an elliptic cone (:func:`fov_stretch`) that knows the
camera's vertical field of view; the metrics keep the circular cone above.
"""

from __future__ import annotations

import functools
from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class CostWeights:
    """Weights of the cost terms.

    The original's panther.yaml values, except ``time``: with its 0.001 the FOV reward (about
    -1 per second with an obstacle in view) makes every plan take the longest allowed time, and a
    receding-horizon planner then slows down forever near the goal. 2.0 outweighs it (tuned on
    the single-trefoil scene: 5-9 s for the 8.5 m diagonal, FOV rate above 90 %).
    """

    jerk: float = 0.0
    yaw: float = 0.01
    fov: float = 100.0
    final: float = 100.0
    time: float = 2.0

    def __post_init__(self) -> None:
        for name, val in asdict(self).items():
            if not (np.isfinite(val) and val >= 0):
                raise ValueError(f"cost weight {name!r} must be a finite number >= 0, got {val}")


def cos_off_axis(rot: ArrayLike, cam_pos: ArrayLike, points: ArrayLike) -> FloatArray:
    """Cosine of the angle between each camera axis (body x) and the direction to each point.

    ``rot`` ``(n, 3, 3)``, ``cam_pos`` ``(n, 3)``, ``points`` ``(n, m, 3)``; returns ``(n, m)``.
    """
    rot = np.asarray(rot, float)
    rel = np.asarray(points, float) - np.asarray(cam_pos, float)[:, None, :]
    dist = np.maximum(np.linalg.norm(rel, axis=-1), 1e-9)
    return np.einsum("nmi,ni->nm", rel, rot[:, :, 0]) / dist


def fov_rate(cos_angle: ArrayLike, fov_x_deg: float, mask: ArrayLike | None = None) -> FloatArray:
    """``sum_i f_i^3`` over the last axis (obstacles), optionally masked; the FOV integrand."""
    f = cos_half_angle(float(fov_x_deg)) - np.asarray(cos_angle, float)
    f3 = f**3
    if mask is not None:
        f3 = np.where(mask, f3, 0.0)
    return f3.sum(axis=-1)


def fov_stretch(fov_x_deg: float, fov_y_deg: float | None) -> float:
    """The FOV term's vertical stretch ``s``: ``0`` for the circular cone (``fov_y_deg`` ``None``).

    With ``r`` the direction to an obstacle, ``x`` the camera axis and ``z`` the camera's up
    axis (the thrust axis), ``x.r / sqrt(|r|^2 + s (z.r)^2)`` is the cosine of the angle after
    the image plane's vertical coordinate is scaled by ``k = tan(fov_x / 2) / tan(fov_y / 2)``
    (``s = k^2 - 1``). That angle reaches ``fov_x / 2`` on the ellipse with half-axes
    ``tan(fov_x / 2)`` and ``tan(fov_y / 2)``, which is inscribed in the frustum's rectangle: an
    obstacle that the term counts as in view is in view, and one on the axis scores as with the
    circular cone.
    """
    if fov_y_deg is None:
        return 0.0
    k = np.tan(np.deg2rad(fov_x_deg) / 2.0) / np.tan(np.deg2rad(fov_y_deg) / 2.0)
    return float(k * k - 1.0)


@functools.lru_cache(maxsize=8)
def cos_half_angle(fov_deg: float) -> float:
    """``cos(fov / 2)`` (computed once per field of view: the env asks at every step)."""
    return float(np.cos(np.deg2rad(fov_deg) / 2.0))


def total_cost(
    weights: CostWeights,
    dt: ArrayLike,
    jerk: ArrayLike,
    yaw_acc: ArrayLike,
    fov_integrand: ArrayLike,
    final_pos: ArrayLike,
    goal: ArrayLike,
    duration: float,
) -> dict[str, float]:
    """Evaluate the cost from samples with quadrature weights ``dt`` (one per sample).

    Returns the weighted terms and their sum under ``"total"``.
    """
    dt = np.asarray(dt, float)
    terms = {
        "jerk": weights.jerk * float(np.sum(dt * np.sum(np.asarray(jerk) ** 2, axis=-1))),
        "yaw": weights.yaw * float(np.sum(dt * np.asarray(yaw_acc) ** 2)),
        "fov": weights.fov * float(np.sum(dt * np.asarray(fov_integrand))),
        "final": weights.final * float(np.sum((np.asarray(final_pos) - np.asarray(goal)) ** 2)),
        "time": weights.time * float(duration),
    }
    terms["total"] = sum(terms.values())
    return terms
