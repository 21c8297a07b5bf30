"""Tests of ``primer_env.core.bspline``.

The Cox-de Boor recursion (:func:`basis`) is checked against closed forms (Bernstein polynomials,
hat functions) and the partition-of-unity property; the fast evaluation paths (power-basis segment
matrices, derivatives, Bezier hulls) are then checked against it, against finite differences and
against Bernstein evaluation written out in the test.
"""

from math import comb

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from primer_env.core.bspline import (
    BSpline,
    basis,
    clamped_uniform_knots,
    segment_matrices,
)

SETTINGS = settings(max_examples=40, deadline=None)


@st.composite
def splines(draw, min_degree=0, max_degree=5, dim=2):
    degree = draw(st.integers(min_degree, max_degree))
    num_seg = draw(st.integers(1, 8))
    duration = draw(st.floats(0.3, 20.0))
    ctrl = draw(arrays(np.float64, (num_seg + degree, dim), elements=st.floats(-10.0, 10.0, width=64)))
    return BSpline(ctrl, degree, duration)


def _times_inside_segments(spline, rng, per_seg=3, lo=0.2, hi=0.8):
    """Times strictly inside the segments, away from the knots."""
    seg = np.repeat(np.arange(spline.num_seg), per_seg)
    u = rng.uniform(lo, hi, len(seg))
    return (seg + u) * spline.h


# --- knots and basis ------------------------------------------------------------------------------


def test_clamped_uniform_knots_layout():
    knots = clamped_uniform_knots(3, 4, 2.0)
    expected = [0, 0, 0, 0, 0.5, 1.0, 1.5, 2, 2, 2, 2]
    np.testing.assert_allclose(knots, expected)


@pytest.mark.parametrize(("degree", "num_seg"), [(-1, 3), (2, 0)])
def test_bad_shape_args_raise(degree, num_seg):
    with pytest.raises(ValueError):
        clamped_uniform_knots(degree, num_seg)


@pytest.mark.parametrize("degree", range(6))
@pytest.mark.parametrize("num_seg", [1, 2, 5, 8])
def test_basis_partition_of_unity_and_nonnegative(degree, num_seg):
    duration = 3.7
    knots = clamped_uniform_knots(degree, num_seg, duration)
    t = np.concatenate([np.linspace(0.0, duration, 301), knots])  # knots included
    values = basis(degree, knots, t)
    assert values.shape == (len(t), num_seg + degree)
    assert np.all(values >= 0.0)
    np.testing.assert_allclose(values.sum(axis=1), 1.0, atol=1e-12)


@pytest.mark.parametrize("degree", range(1, 6))
def test_basis_single_segment_is_bernstein(degree):
    duration = 2.5
    knots = clamped_uniform_knots(degree, 1, duration)
    t = np.linspace(0.0, duration, 41)
    u = t / duration
    expected = np.stack([comb(degree, i) * u**i * (1 - u) ** (degree - i) for i in range(degree + 1)], axis=1)
    np.testing.assert_allclose(basis(degree, knots, t), expected, atol=1e-12)


def test_degree_one_spline_interpolates_linearly():
    ctrl = np.array([0.0, 2.0, -1.0, 5.0])  # 3 segments on [0, 3]: hat functions
    spline = BSpline(ctrl, 1, 3.0)
    np.testing.assert_allclose(spline([0.0, 1.0, 2.0, 3.0]), ctrl, atol=1e-12)
    np.testing.assert_allclose(spline([0.5, 1.25, 2.9]), [1.0, 1.25, 4.4], atol=1e-12)


# --- evaluation -----------------------------------------------------------------------------------


@pytest.mark.parametrize("degree", range(1, 6))
@pytest.mark.parametrize("num_seg", [1, 3, 7])
def test_call_equals_basis_times_ctrl(degree, num_seg):
    rng = np.random.default_rng(10 * degree + num_seg)
    duration = rng.uniform(0.5, 8.0)
    ctrl = rng.uniform(-5.0, 5.0, (num_seg + degree, 3))
    spline = BSpline(ctrl, degree, duration)
    knots = clamped_uniform_knots(degree, num_seg, duration)
    t = np.concatenate([rng.uniform(0.0, duration, 50), [0.0, duration]])
    np.testing.assert_allclose(spline(t), basis(degree, knots, t) @ ctrl, atol=1e-10)


def test_clamped_ends_and_time_clamping():
    ctrl = np.array([[1.0, -1.0], [4.0, 0.0], [2.0, 3.0], [-2.0, 7.0], [0.5, 0.5]])
    spline = BSpline(ctrl, 3, 2.0)
    np.testing.assert_allclose(spline([0.0, -1.0]), ctrl[[0, 0]], atol=1e-12)
    np.testing.assert_allclose(spline([2.0, 5.0]), ctrl[[-1, -1]], atol=1e-12)


def test_scalar_control_points_give_1d_values():
    spline = BSpline([0.0, 1.0, 2.0, 3.0], 3, 1.0)  # Bezier with equally spaced points: c(t)=3t
    out = spline([0.0, 0.25, 1.0])
    assert out.shape == (3,)
    np.testing.assert_allclose(out, [0.0, 0.75, 3.0], atol=1e-12)
    np.testing.assert_allclose(spline([0.4], nu=1), [3.0], atol=1e-12)


@pytest.mark.parametrize("duration", [0.0, -1.0, np.inf, np.nan])
def test_bad_duration_raises(duration):
    with pytest.raises(ValueError, match="duration"):
        BSpline(np.zeros((4, 3)), 3, duration)


def _central_difference(spline, t, nu, h):
    f = spline
    if nu == 1:
        return (f(t + h) - f(t - h)) / (2 * h)
    if nu == 2:
        return (f(t + h) - 2 * f(t) + f(t - h)) / h**2
    # The O(h^4) stencil: its error term has the 7th derivative, zero for degree <= 6, so it is
    # exact for every spline drawn here (the 4-point one is off by h^2 f^(5) / 4 at degree 5).
    return (
        -f(t + 3 * h) + 8 * f(t + 2 * h) - 13 * f(t + h) + 13 * f(t - h) - 8 * f(t - 2 * h) + f(t - 3 * h)
    ) / (8 * h**3)


@SETTINGS
@given(spline=splines(min_degree=1), nu=st.integers(1, 3), seed=st.integers(0, 2**16))
def test_derivatives_match_finite_differences(spline, nu, seed):
    rng = np.random.default_rng(seed)
    t = _times_inside_segments(spline, rng)
    # The stencil (at most 3h) stays inside the segment; the third difference divides by h^3,
    # so it takes a larger step against round-off (it is exact up to degree 6).
    h = (1e-3 if nu < 3 else 1e-2) * spline.h
    expected = _central_difference(spline, t, nu, h)
    scale = (1.0 + np.abs(spline.ctrl).max()) / spline.h**nu
    # Round-off of the stencil grows with the derivative itself: relative and absolute bounds.
    np.testing.assert_allclose(spline(t, nu=nu), expected, atol=1e-4 * scale, rtol=1e-5)


@SETTINGS
@given(spline=splines(min_degree=1), seed=st.integers(0, 2**16))
def test_derivative_spline_equals_first_derivative(spline, seed):
    rng = np.random.default_rng(seed)
    t = np.concatenate([_times_inside_segments(spline, rng, lo=0.0, hi=1.0), [0.0]])
    deriv = spline.derivative()
    assert deriv.degree == spline.degree - 1
    assert deriv.num_seg == spline.num_seg
    scale = (1.0 + np.abs(spline.ctrl).max()) / spline.h
    np.testing.assert_allclose(deriv(t), spline(t, nu=1), atol=1e-9 * scale)


def test_derivative_of_degree_zero_raises():
    with pytest.raises(ValueError):
        BSpline(np.zeros(3), 0, 1.0).derivative()


def test_derivative_beyond_degree_is_zero():
    spline = BSpline(np.arange(8.0).reshape(4, 2), 2, 1.0)
    np.testing.assert_array_equal(spline([0.1, 0.7], nu=3), np.zeros((2, 2)))


# --- segment matrices and Bezier hulls ------------------------------------------------------------


@pytest.mark.parametrize("degree", range(1, 6))
@pytest.mark.parametrize("num_seg", [1, 2, 7])
def test_segment_matrices_reproduce_basis(degree, num_seg):
    mats = segment_matrices(degree, num_seg)
    assert mats.shape == (num_seg, degree + 1, degree + 1)
    duration = 4.2
    h = duration / num_seg
    knots = clamped_uniform_knots(degree, num_seg, duration)
    u = np.linspace(0.0, 0.999, 23)
    powers = u[:, None] ** np.arange(degree + 1)
    for j in range(num_seg):
        full = basis(degree, knots, (j + u) * h)
        np.testing.assert_allclose(powers @ mats[j], full[:, j : j + degree + 1], atol=1e-10)
        outside = np.delete(full, np.arange(j, j + degree + 1), axis=1)
        np.testing.assert_allclose(outside, 0.0, atol=1e-12)


def _bernstein(points, w):
    """Evaluate the Bezier curve with control points ``points`` (p+1, dim) at ``w`` in [0, 1]."""
    p = len(points) - 1
    weights = np.stack([comb(p, i) * w**i * (1 - w) ** (p - i) for i in range(p + 1)], axis=1)
    return weights @ points


@SETTINGS
@given(spline=splines(min_degree=1), pieces=st.integers(1, 4))
def test_bezier_points_bound_and_reproduce_each_part(spline, pieces):
    parts = spline.num_seg * pieces
    bez = spline.bezier_points(pieces)
    assert bez.shape == (parts, spline.degree + 1, spline.ctrl.shape[1])
    width = spline.duration / parts
    w = np.linspace(0.0, 1.0, 40)
    scale = 1.0 + np.abs(spline.ctrl).max()
    tol = 1e-9 * scale
    for i in range(parts):
        t = (i + w) * width
        if i == parts - 1:
            t[-1] = spline.duration  # avoid rounding past the end
        values = spline(t)
        assert np.all(values >= bez[i].min(axis=0) - tol)
        assert np.all(values <= bez[i].max(axis=0) + tol)
        # Stronger: they are the Bernstein points of this part (ends interpolate, curve matches).
        np.testing.assert_allclose(_bernstein(bez[i], w), values, atol=1e-8 * scale)


def test_segment_ctrl_is_sliding_window():
    ctrl = np.arange(12.0).reshape(6, 2)
    hull = BSpline(ctrl, 3, 1.0).segment_ctrl()
    assert hull.shape == (3, 4, 2)
    for j in range(3):
        np.testing.assert_array_equal(hull[j], ctrl[j : j + 4])
