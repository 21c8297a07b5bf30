"""Tests of ``primer_env.core.camera``: attitude from the flat outputs and the FOV frustum.

Attitudes are checked for being rotations with the thrust axis a + g e_z and, for level flight and
tilts along the heading, against the rotation written out by hand. ``Camera.in_fov`` is checked on
hand-placed points just inside and just outside each edge of the 76 x 47 deg, 6 m frustum.
"""

import math

import numpy as np
import pytest

from primer_env.core.camera import GRAVITY, Camera, attitude_from_flat

CAM = Camera()  # 76 x 47 deg, 6 m


def _deg(d):
    return math.radians(d)


def _sees(rot, cam_pos, point, camera=CAM):
    return bool(camera.in_fov(rot, np.asarray(cam_pos, float)[None], np.asarray(point)[None])[0, 0])


# --- attitude -------------------------------------------------------------------------------------


def test_attitude_is_rotation_with_thrust_axis():
    rng = np.random.default_rng(0)
    acc = rng.uniform(-15.0, 15.0, (200, 3))
    acc[:, 2] = np.maximum(acc[:, 2], -GRAVITY + 0.5)  # keep clear of free fall
    yaw = rng.uniform(-4.0, 4.0, 200)
    rot = attitude_from_flat(acc, yaw)
    assert rot.shape == (200, 3, 3)
    np.testing.assert_allclose(
        rot.transpose(0, 2, 1) @ rot, np.broadcast_to(np.eye(3), rot.shape), atol=1e-12
    )
    np.testing.assert_allclose(np.linalg.det(rot), 1.0, atol=1e-12)
    thrust = acc + np.array([0.0, 0.0, GRAVITY])
    np.testing.assert_allclose(
        rot[:, :, 2], thrust / np.linalg.norm(thrust, axis=1, keepdims=True), atol=1e-12
    )


@pytest.mark.parametrize("yaw", [0.0, 0.3, math.pi / 2, -2.5, math.pi])
def test_level_attitude_is_yaw_rotation(yaw):
    rot = attitude_from_flat(np.zeros((1, 3)), [yaw])[0]
    c, s = math.cos(yaw), math.sin(yaw)
    np.testing.assert_allclose(rot, [[c, -s, 0], [s, c, 0], [0, 0, 1]], atol=1e-12)


@pytest.mark.parametrize("yaw", [0.0, 0.7, math.pi / 2, -2.0])
@pytest.mark.parametrize("forward_acc", [3.0, 20.0, -5.0])
def test_tilt_along_heading_keeps_heading(yaw, forward_acc):
    c, s = math.cos(yaw), math.sin(yaw)
    acc = np.array([[forward_acc * c, forward_acc * s, 0.0]])
    rot = attitude_from_flat(acc, [yaw])[0]
    theta = math.atan2(forward_acc, GRAVITY)  # pitch, nose down when accelerating forward
    ct, st = math.cos(theta), math.sin(theta)
    np.testing.assert_allclose(rot[:, 0], [ct * c, ct * s, -st], atol=1e-12)
    np.testing.assert_allclose(rot[:, 1], [-s, c, 0.0], atol=1e-12)
    np.testing.assert_allclose(rot[:, 2], [st * c, st * s, ct], atol=1e-12)


def test_sideways_tilt_keeps_heading():
    # Accelerating to the left (+y of a yaw-0 drone) rolls about the body x axis only.
    rot = attitude_from_flat([[0.0, 5.0, 0.0]], [0.0])[0]
    np.testing.assert_allclose(rot[:, 0], [1.0, 0.0, 0.0], atol=1e-12)


@pytest.mark.parametrize("acc_z", [-GRAVITY, -2 * GRAVITY])
def test_free_fall_and_inverted_are_still_rotations(acc_z):
    rot = attitude_from_flat([[0.0, 0.0, acc_z]], [0.4])[0]
    np.testing.assert_allclose(rot.T @ rot, np.eye(3), atol=1e-12)
    assert np.linalg.det(rot) == pytest.approx(1.0)
    assert np.all(np.isfinite(rot))


# --- frustum --------------------------------------------------------------------------------------

LEVEL = np.eye(3)
ORIGIN = np.array([1.0, 2.0, 3.0])


def _at(x, y, z):
    """A world point at offset (x, y, z) from the camera."""
    return ORIGIN + np.array([x, y, z])


@pytest.mark.parametrize(
    ("offset", "seen"),
    [
        ((2.0, 0.0, 0.0), True),
        ((-2.0, 0.0, 0.0), False),
        ((5.9, 0.0, 0.0), True),
        ((6.1, 0.0, 0.0), False),
        ((7.0, 0.0, 0.0), False),
        ((0.0, 2.0, 0.0), False),
        ((0.0, 0.0, 2.0), False),
        ((2.0, 2.0 * math.tan(_deg(37.5)), 0.0), True),
        ((2.0, 2.0 * math.tan(_deg(38.5)), 0.0), False),
        ((2.0, -2.0 * math.tan(_deg(37.5)), 0.0), True),
        ((2.0, -2.0 * math.tan(_deg(38.5)), 0.0), False),
        ((2.0, 0.0, 2.0 * math.tan(_deg(23.0))), True),
        ((2.0, 0.0, 2.0 * math.tan(_deg(24.0))), False),
        ((2.0, 0.0, -2.0 * math.tan(_deg(23.0))), True),
        ((2.0, 0.0, -2.0 * math.tan(_deg(24.0))), False),
    ],
)
def test_level_drone_frustum(offset, seen):
    assert _sees(LEVEL, ORIGIN, ORIGIN + np.array(offset)) is seen
    # The attitude of a hovering drone with yaw 0 is the identity.
    rot = attitude_from_flat(np.zeros((1, 3)), [0.0])
    assert _sees(rot, ORIGIN, ORIGIN + np.array(offset)) is seen


def test_yawed_drone_looks_along_its_heading():
    rot = attitude_from_flat(np.zeros((1, 3)), [math.pi / 2])
    assert _sees(rot, ORIGIN, _at(0.0, 3.0, 0.0))
    assert not _sees(rot, ORIGIN, _at(3.0, 0.0, 0.0))
    assert not _sees(rot, ORIGIN, _at(0.0, -3.0, 0.0))
    # 37.5 deg to the drone's left is -x in the world.
    assert _sees(rot, ORIGIN, _at(-2.0 * math.tan(_deg(37.5)), 2.0, 0.0))
    assert not _sees(rot, ORIGIN, _at(-2.0 * math.tan(_deg(38.5)), 2.0, 0.0))


@pytest.mark.parametrize("yaw", [0.0, math.pi / 2])
def test_tilted_drone_looks_down(yaw):
    c, s = math.cos(yaw), math.sin(yaw)
    rot = attitude_from_flat([[20.0 * c, 20.0 * s, 0.0]], [yaw])
    theta = math.atan2(20.0, GRAVITY)  # about 64 deg nose down
    ahead_below = ORIGIN + 3.0 * np.array([math.cos(theta) * c, math.cos(theta) * s, -math.sin(theta)])
    level = attitude_from_flat(np.zeros((1, 3)), [yaw])
    assert _sees(rot, ORIGIN, ahead_below)
    assert not _sees(level, ORIGIN, ahead_below)
    straight_ahead = ORIGIN + 3.0 * np.array([c, s, 0.0])
    assert _sees(level, ORIGIN, straight_ahead)
    assert not _sees(rot, ORIGIN, straight_ahead)


def test_custom_camera_edges():
    cam = Camera(fov_x_deg=90.0, fov_y_deg=60.0, depth=10.0)
    assert cam.tan_half_x == pytest.approx(1.0)
    assert cam.tan_half_y == pytest.approx(math.tan(_deg(30.0)))
    assert _sees(LEVEL, ORIGIN, _at(3.0, 2.9, 0.0), cam)
    assert not _sees(LEVEL, ORIGIN, _at(3.0, 3.1, 0.0), cam)
    assert _sees(LEVEL, ORIGIN, _at(9.0, 0.0, 0.0), cam)
    assert not _sees(LEVEL, ORIGIN, _at(3.0, 0.0, 3.0 * math.tan(_deg(31.0))), cam)


def test_batched_cameras_and_points():
    rot = attitude_from_flat(np.zeros((2, 3)), [0.0, math.pi])
    cams = np.zeros((2, 3))
    shared = np.array([[2.0, 0.0, 0.0], [-2.0, 0.0, 0.0], [8.0, 0.0, 0.0]])
    np.testing.assert_array_equal(CAM.in_fov(rot, cams, shared), [[True, False, False], [False, True, False]])
    per_cam = np.stack([shared, -shared])
    np.testing.assert_array_equal(
        CAM.in_fov(rot, cams, per_cam), [[True, False, False], [True, False, False]]
    )
    np.testing.assert_array_equal(CAM.in_range(cams, shared), [[True, True, False]] * 2)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"fov_x_deg": 0.0}, "fov_x_deg"),
        ({"fov_x_deg": 180.0}, "fov_x_deg"),
        ({"fov_x_deg": -10.0}, "fov_x_deg"),
        ({"fov_y_deg": 200.0}, "fov_y_deg"),
        ({"fov_y_deg": 0.0}, "fov_y_deg"),
        ({"depth": 0.0}, "depth"),
        ({"depth": -1.0}, "depth"),
    ],
)
def test_invalid_camera_raises(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Camera(**kwargs)


def test_view_matches_in_fov_in_range_and_the_off_axis_cosine():
    from primer_env.core.cost import cos_off_axis

    rng = np.random.default_rng(11)
    rot = attitude_from_flat(rng.normal(0, 5, (6, 3)), rng.uniform(-np.pi, np.pi, 6))
    cam_pos = rng.normal(size=(6, 3))
    points = cam_pos[:, None, :] + rng.normal(0, 4, (6, 50, 3))
    camera = Camera()
    in_view, in_range, cos_axis = camera.view(rot, cam_pos, points)
    np.testing.assert_array_equal(in_range, camera.in_range(cam_pos, points))
    np.testing.assert_allclose(cos_axis, cos_off_axis(rot, cam_pos, points), atol=1e-12)
    # Inside the frustum means in front, in range and within both half-angles (computed here).
    rel = np.einsum("nji,nmj->nmi", rot, points - cam_pos[:, None, :])
    ang_x = np.degrees(np.arctan2(np.abs(rel[..., 1]), rel[..., 0]))
    ang_y = np.degrees(np.arctan2(np.abs(rel[..., 2]), rel[..., 0]))
    expected = (rel[..., 0] > 0) & (ang_x <= 38.0) & (ang_y <= 23.5) & in_range
    np.testing.assert_array_equal(in_view, expected)
    assert in_view.any() and (~in_view).any()
