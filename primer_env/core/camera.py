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
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]
GRAVITY = 9.81
_G_VEC = np.array([0.0, 0.0, GRAVITY])
_E_Z = np.array([0.0, 0.0, 1.0])


def attitude_from_flat(acc: ArrayLike, yaw: ArrayLike) -> FloatArray:
    """Body-to-world rotation matrices from accelerations ``(n, 3)`` and yaws ``(n,)``.

    ``R = R_abc @ R_z(yaw)`` where ``R_abc`` is the minimal rotation taking ``e_z`` to the thrust
    axis ``(a + g e_z) / |a + g e_z|``. Free fall straight down (thrust axis ``-e_z``) is singular
    for this chart; it is resolved by flipping about the x axis.
    """
    acc = np.atleast_2d(np.asarray(acc, dtype=float))
    yaw = np.atleast_1d(np.asarray(yaw, dtype=float))
    xi = acc + _G_VEC
    norm = np.sqrt((xi * xi).sum(axis=1, keepdims=True))
    zb = np.where(norm > 1e-9, xi / np.maximum(norm, 1e-12), _E_Z)
    a, b, c = zb[:, 0], zb[:, 1], zb[:, 2]
    # R_abc (the minimal rotation e_z -> zb, Rodrigues) has columns e_x - a w and e_y - b w with
    # w = (a, b, 0) / (1 + c) + e_z; the heading then rotates them by the yaw in their plane.
    w = zb / np.maximum(1.0 + c, 1e-9)[:, None]
    w[:, 2] = 1.0
    cy, sy = np.cos(yaw), np.sin(yaw)
    # The columns are written in place (cheaper than stacking for the env's many small batches).
    rot = np.empty((len(zb), 3, 3))
    np.multiply(-(a * cy + b * sy)[:, None], w, out=rot[:, :, 0])
    rot[:, 0, 0] += cy
    rot[:, 1, 0] += sy
    np.multiply(-(b * cy - a * sy)[:, None], w, out=rot[:, :, 1])
    rot[:, 0, 1] -= sy
    rot[:, 1, 1] += cy
    rot[:, :, 2] = zb
    flip = c < -1.0 + 1e-9
    if flip.any():  # thrust straight down: that chart is singular, flip about x (then the yaw)
        cf, sf = np.cos(yaw[flip]), np.sin(yaw[flip])
        rot[flip] = np.diag([1.0, -1.0, -1.0]) @ np.stack(
            [
                np.stack([cf, -sf, 0 * cf], -1),
                np.stack([sf, cf, 0 * cf], -1),
                np.tile([0.0, 0.0, 1.0], (len(cf), 1)),
            ],
            axis=1,
        )
    return rot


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
        rot = np.asarray(rot, float).reshape(-1, 3, 3)
        cam_pos = np.atleast_2d(np.asarray(cam_pos, float))
        rel = _points(points, len(cam_pos)) - cam_pos[:, None, :]
        body = rel @ rot  # rows R^T (P - p)
        x = body[..., 0]
        dist = np.sqrt((rel * rel).sum(axis=-1))
        in_range = dist <= self.depth
        inside = (np.abs(body[..., 1]) <= self.tan_half_x * x) & (np.abs(body[..., 2]) <= self.tan_half_y * x)
        return (x > 0.0) & inside & in_range, in_range, x / np.maximum(dist, 1e-9)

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


def _points(points: ArrayLike, n: int) -> FloatArray:
    points = np.asarray(points, float)
    if points.ndim == 2:
        points = np.broadcast_to(points, (n, *points.shape))
    return points
