"""Camera attitude from the flat outputs and the limited field of view.

The thrust axis of a multirotor is parallel to ``a + g e_z``; together with the yaw this fixes the
attitude (the Hopf-fibration parametrization used by PANTHER/PRIMER). The camera looks along the
body x axis; an obstacle is *in view* when its centre lies inside the pinhole frustum
(``fov_x`` horizontal by ``fov_y`` vertical) and within ``depth`` metres.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]
GRAVITY = 9.81


def attitude_from_flat(acc: ArrayLike, yaw: ArrayLike) -> FloatArray:
    """Body-to-world rotation matrices from accelerations ``(n, 3)`` and yaws ``(n,)``.

    ``R = R_abc @ R_z(yaw)`` where ``R_abc`` is the minimal rotation taking ``e_z`` to the thrust
    axis ``(a + g e_z) / |a + g e_z|``. Free fall straight down (thrust axis ``-e_z``) is singular
    for this chart; it is resolved by flipping about the x axis.
    """
    acc = np.ascontiguousarray(np.atleast_2d(np.asarray(acc, dtype=float)))
    yaw = np.ascontiguousarray(np.atleast_1d(np.asarray(yaw, dtype=float)))
    rot = np.empty((len(acc), 3, 3))
    _attitudes(acc, np.broadcast_to(yaw, (len(acc),)).copy() if len(yaw) != len(acc) else yaw, rot)
    return rot


@njit(cache=True)
def _attitudes(acc, yaw, rot) -> None:
    for r in range(len(acc)):
        xi0, xi1, xi2 = acc[r, 0], acc[r, 1], acc[r, 2] + GRAVITY
        norm = np.sqrt(xi0 * xi0 + xi1 * xi1 + xi2 * xi2)
        if norm > 1e-9:
            scale = max(norm, 1e-12)
            a, b, c = xi0 / scale, xi1 / scale, xi2 / scale
        else:
            a, b, c = 0.0, 0.0, 1.0
        cy, sy = np.cos(yaw[r]), np.sin(yaw[r])
        if c < -1.0 + 1e-9:  # thrust straight down: that chart is singular, flip about x (then the yaw)
            rot[r, 0, 0], rot[r, 0, 1], rot[r, 0, 2] = cy, -sy, 0.0
            rot[r, 1, 0], rot[r, 1, 1], rot[r, 1, 2] = -sy, -cy, -0.0
            rot[r, 2, 0], rot[r, 2, 1], rot[r, 2, 2] = -0.0, -0.0, -1.0
            continue
        # R_abc (the minimal rotation e_z -> zb, Rodrigues) has columns e_x - a w and e_y - b w
        # with w = (a, b, 0) / (1 + c) + e_z; the heading then rotates them by the yaw in their plane.
        d = max(1.0 + c, 1e-9)
        w0, w1, w2 = a / d, b / d, 1.0
        k0 = -(a * cy + b * sy)
        k1 = -(b * cy - a * sy)
        rot[r, 0, 0], rot[r, 1, 0], rot[r, 2, 0] = k0 * w0 + cy, k0 * w1 + sy, k0 * w2
        rot[r, 0, 1], rot[r, 1, 1], rot[r, 2, 1] = k1 * w0 - sy, k1 * w1 + cy, k1 * w2
        rot[r, 0, 2], rot[r, 1, 2], rot[r, 2, 2] = a, b, c


@dataclass(frozen=True)
class Camera:
    """A pinhole frustum along the body x axis.

    Args:
        fov_x_deg: full horizontal field of view in degrees, in (0, 180).
        fov_y_deg: full vertical field of view in degrees, in (0, 180).
        depth: maximum range in metres (> 0).
    """

    fov_x_deg: float = 76.0
    fov_y_deg: float = 47.0
    depth: float = 6.0

    def __post_init__(self) -> None:
        for name in ("fov_x_deg", "fov_y_deg"):
            val = getattr(self, name)
            if not 0.0 < val < 180.0:
                raise ValueError(f"{name} must be in (0, 180) degrees, got {val}")
        if not self.depth > 0:
            raise ValueError(f"depth must be > 0 m, got {self.depth}")

    @functools.cached_property
    def tan_half_x(self) -> float:
        return float(np.tan(np.deg2rad(self.fov_x_deg) / 2.0))

    @functools.cached_property
    def tan_half_y(self) -> float:
        return float(np.tan(np.deg2rad(self.fov_y_deg) / 2.0))

    def view(
        self, rot: ArrayLike, cam_pos: ArrayLike, points: ArrayLike
    ) -> tuple[NDArray[np.bool_], NDArray[np.bool_], FloatArray]:
        """:meth:`in_fov`, :meth:`in_range` and the cosine of each point's angle off the camera
        axis, from one pass over the geometry (same shapes as :meth:`in_fov`)."""
        rot = np.ascontiguousarray(np.asarray(rot, float).reshape(-1, 3, 3))
        cam_pos = np.ascontiguousarray(np.atleast_2d(np.asarray(cam_pos, float)))
        points = np.ascontiguousarray(_points(points, len(cam_pos)))
        shape = points.shape[:-1]
        in_view, in_range = np.empty(shape, dtype=bool), np.empty(shape, dtype=bool)
        cos = np.empty(shape)
        _view(rot, cam_pos, points, self.tan_half_x, self.tan_half_y, self.depth, in_view, in_range, cos)
        return in_view, in_range, cos

    def in_range(self, cam_pos: ArrayLike, points: ArrayLike) -> NDArray[np.bool_]:
        """Whether each point is within ``depth`` of the camera; shape ``(n, m)``."""
        cam_pos = np.atleast_2d(np.asarray(cam_pos, float))
        points = _points(points, len(cam_pos))
        return np.linalg.norm(points - cam_pos[:, None, :], axis=-1) <= self.depth

    def in_fov(self, rot: ArrayLike, cam_pos: ArrayLike, points: ArrayLike) -> NDArray[np.bool_]:
        """Whether points are inside the frustum and in range.

        Args:
            rot: body-to-world rotations, shape ``(n, 3, 3)`` (or ``(3, 3)``).
            cam_pos: camera positions, shape ``(n, 3)``.
            points: world points, shape ``(n, m, 3)`` or ``(m, 3)`` (shared by all cameras).

        Returns:
            Boolean array of shape ``(n, m)``.
        """
        return self.view(rot, cam_pos, points)[0]


@njit(cache=True)
def _view(rot, cam, points, tan_x, tan_y, depth, in_view, in_range, cos) -> None:
    for r in range(len(cam)):
        for i in range(points.shape[1]):
            rel0 = points[r, i, 0] - cam[r, 0]
            rel1 = points[r, i, 1] - cam[r, 1]
            rel2 = points[r, i, 2] - cam[r, 2]
            # The body frame: rows R^T (P - p).
            x = rel0 * rot[r, 0, 0] + rel1 * rot[r, 1, 0] + rel2 * rot[r, 2, 0]
            y = rel0 * rot[r, 0, 1] + rel1 * rot[r, 1, 1] + rel2 * rot[r, 2, 1]
            z = rel0 * rot[r, 0, 2] + rel1 * rot[r, 1, 2] + rel2 * rot[r, 2, 2]
            dist = np.sqrt(rel0 * rel0 + rel1 * rel1 + rel2 * rel2)
            in_range[r, i] = dist <= depth
            inside = abs(y) <= tan_x * x and abs(z) <= tan_y * x
            in_view[r, i] = x > 0.0 and inside and in_range[r, i]
            cos[r, i] = x / max(dist, 1e-9)


def _points(points: ArrayLike, n: int) -> FloatArray:
    points = np.asarray(points, float)
    if points.ndim == 2:
        points = np.broadcast_to(points, (n, *points.shape))
    return points
