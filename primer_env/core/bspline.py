"""Clamped uniform B-splines of any degree, evaluated many times at once.

A clamped uniform B-spline of degree ``p`` with ``m`` segments on ``[0, T]`` has ``m + p`` control
points and the knot vector ``[0]*(p+1), T/m, 2T/m, ..., [T]*(p+1)``. Inside segment ``j`` the curve is
a polynomial that depends only on control points ``j .. j+p``, so each segment can be written as

    c_j(u) = sum_k u**k * (M_j @ Q[j:j+p+1])[k],    u = (t - t_j) / h in [0, 1],  h = T / m,

with a constant ``(p+1) x (p+1)`` matrix ``M_j`` per segment (:func:`segment_matrices`). Those matrices
are what makes evaluation cheap here and what the CasADi experts reuse symbolically. The
Cox-de Boor recursion (:func:`basis`) is the independent definition they are tested against.

Hulls: segment ``j`` lies in the convex hull of its ``p + 1`` control points (the control-point hull);
:func:`bezier_points` gives the tighter Bernstein (Bezier) points of any sub-interval of a segment.
"""

from __future__ import annotations

import functools
from math import comb

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


def clamped_uniform_knots(degree: int, num_seg: int, duration: float = 1.0) -> FloatArray:
    """Knot vector of a clamped uniform B-spline on ``[0, duration]``."""
    _check_shape_args(degree, num_seg)
    inner = np.linspace(0.0, duration, num_seg + 1)
    return np.concatenate([np.zeros(degree), inner, np.full(degree, duration)])


def basis(degree: int, knots: ArrayLike, t: ArrayLike) -> FloatArray:
    """Cox-de Boor basis functions ``N_{i,degree}(t)``; shape ``(len(t), len(knots) - degree - 1)``.

    The right end of the knot span is closed so that ``t = knots[-1]`` evaluates to the last
    control point, as a clamped spline should.
    """
    knots = np.asarray(knots, dtype=float)
    t = np.atleast_1d(np.asarray(t, dtype=float))
    n_basis = len(knots) - degree - 1
    last = knots[-1]
    # Degree 0: indicator of [k_i, k_{i+1}); the last non-empty span is closed at the right end.
    lo, hi = knots[:-1], knots[1:]
    values = ((t[:, None] >= lo) & (t[:, None] < hi)).astype(float)
    nonempty = np.nonzero(hi > lo)[0]
    at_end = t >= last
    values[at_end, :] = 0.0
    values[at_end, nonempty[-1]] = 1.0
    for p in range(1, degree + 1):
        n = len(knots) - p - 1
        left_den = knots[p : p + n] - knots[:n]
        right_den = knots[p + 1 : p + 1 + n] - knots[1 : 1 + n]
        with np.errstate(divide="ignore", invalid="ignore"):
            left = np.where(left_den > 0, (t[:, None] - knots[:n]) / left_den, 0.0)
            right = np.where(right_den > 0, (knots[p + 1 : p + 1 + n] - t[:, None]) / right_den, 0.0)
        values = left * values[:, :n] + right * values[:, 1 : n + 1]
    return values[:, :n_basis]


@functools.cache
def segment_matrices(degree: int, num_seg: int) -> FloatArray:
    """Per-segment power-basis matrices ``M``, shape ``(num_seg, degree+1, degree+1)``.

    ``M[j] @ Q[j:j+degree+1]`` holds the coefficients (ascending powers of the local time
    ``u in [0, 1]``) of segment ``j``. They do not depend on the duration. Read-only.
    """
    _check_shape_args(degree, num_seg)
    knots = clamped_uniform_knots(degree, num_seg, float(num_seg))
    # Sample degree+1 interior points per segment and solve the Vandermonde system exactly.
    u = (np.arange(degree + 1) + 0.5) / (degree + 1)
    vander = u[:, None] ** np.arange(degree + 1)
    mats = np.empty((num_seg, degree + 1, degree + 1))
    for j in range(num_seg):
        values = basis(degree, knots, j + u)[:, j : j + degree + 1]
        mats[j] = np.linalg.solve(vander, values)
    mats.setflags(write=False)
    return mats


@functools.cache
def _bezier_from_power(degree: int) -> FloatArray:
    """Matrix taking ascending power coefficients on [0, 1] to Bernstein control points."""
    mat = np.zeros((degree + 1, degree + 1))
    for i in range(degree + 1):
        for k in range(i + 1):
            mat[i, k] = comb(i, k) / comb(degree, k)
    return mat


@functools.cache
def _subinterval_power(degree: int, pieces: int) -> FloatArray:
    """Matrices re-expanding a power polynomial on [0, 1] onto ``pieces`` equal sub-intervals.

    Returns shape ``(pieces, degree+1, degree+1)``: ``S[s] @ c`` are the coefficients of
    ``c(u)`` with ``u = (s + w) / pieces`` as a polynomial in ``w in [0, 1]``.
    """
    mats = np.zeros((pieces, degree + 1, degree + 1))
    for s in range(pieces):
        a, b = s / pieces, 1.0 / pieces  # u = a + b w
        for k in range(degree + 1):  # term u**k = sum_i C(k,i) a**(k-i) b**i w**i
            for i in range(k + 1):
                mats[s, i, k] = comb(k, i) * a ** (k - i) * b**i
    return mats


@functools.cache
def bezier_matrices(degree: int, num_seg: int, pieces: int = 1) -> FloatArray:
    """Matrices from a segment's control points to the Bezier points of its sub-intervals.

    Shape ``(num_seg, pieces, degree+1, degree+1)``: ``B[j, s] @ Q[j:j+degree+1]`` are the
    Bernstein points of the ``s``-th of ``pieces`` equal parts of segment ``j``. Each part lies in
    the convex hull of its Bernstein points, which is tighter than the control-point hull.
    """
    seg = segment_matrices(degree, num_seg)
    sub = _subinterval_power(degree, pieces)
    to_bez = _bezier_from_power(degree)
    out = np.einsum("ab,sbc,jcd->jsad", to_bez, sub, seg)
    out.setflags(write=False)
    return out


class BSpline:
    """A clamped uniform B-spline ``c(t)`` on ``[0, duration]`` with vector-valued control points.

    Args:
        ctrl: control points, shape ``(num_seg + degree, dim)`` (or ``(num_seg + degree,)``).
        degree: polynomial degree ``p >= 0``.
        duration: total time ``T > 0``; time outside ``[0, T]`` is clamped to it.
    """

    def __init__(self, ctrl: ArrayLike, degree: int, duration: float) -> None:
        ctrl = np.asarray(ctrl, dtype=float)
        self.scalar = ctrl.ndim == 1
        self.ctrl = ctrl[:, None] if self.scalar else ctrl
        if self.ctrl.ndim != 2:
            raise ValueError(f"ctrl must be 1-D or 2-D, got shape {ctrl.shape}")
        if not duration > 0 or not np.isfinite(duration):
            raise ValueError(f"duration must be a positive finite number, got {duration}")
        self.degree = int(degree)
        self.num_seg = self.ctrl.shape[0] - self.degree
        _check_shape_args(self.degree, self.num_seg)
        self.duration = float(duration)
        self.h = self.duration / self.num_seg
        seg = segment_matrices(self.degree, self.num_seg)
        idx = np.arange(self.num_seg)[:, None] + np.arange(self.degree + 1)
        # coeffs[j, k, :] multiplies u**k inside segment j.
        self.coeffs = np.einsum("jkl,jld->jkd", seg, self.ctrl[idx])

    def __call__(self, t: ArrayLike, nu: int = 0) -> FloatArray:
        """Value (``nu = 0``) or ``nu``-th time derivative at times ``t``; shape ``(len(t), dim)``."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        s = np.clip(t, 0.0, self.duration) / self.h
        j = np.minimum(s.astype(np.int64), self.num_seg - 1)
        u = s - j
        p = self.degree
        if nu > p:
            out = np.zeros((len(t), self.ctrl.shape[1]))
        else:
            c = self.coeffs[j]  # (n, p+1, dim)
            # Derivative of the power series in u, then chain rule du/dt = 1/h.
            powers = np.arange(nu, p + 1)
            fall = np.ones(len(powers))
            for r in range(nu):
                fall *= powers - r
            terms = c[:, nu:, :] * fall[None, :, None]
            out = terms[:, -1, :]
            for k in range(terms.shape[1] - 2, -1, -1):
                out = out * u[:, None] + terms[:, k, :]
            out = out / self.h**nu
        return out[:, 0] if self.scalar else out

    def derivative(self) -> BSpline:
        """The derivative as a B-spline of one degree less (its control points are the hodograph)."""
        if self.degree == 0:
            raise ValueError("a degree-0 spline has no spline derivative")
        knots = clamped_uniform_knots(self.degree, self.num_seg, self.duration)
        p = self.degree
        den = knots[p + 1 : p + 1 + len(self.ctrl) - 1] - knots[1 : len(self.ctrl)]
        d = p * (self.ctrl[1:] - self.ctrl[:-1]) / den[:, None]
        return BSpline(d[:, 0] if self.scalar else d, p - 1, self.duration)

    def segment_ctrl(self) -> FloatArray:
        """Control-point hull of every segment: shape ``(num_seg, degree + 1, dim)``."""
        idx = np.arange(self.num_seg)[:, None] + np.arange(self.degree + 1)
        return self.ctrl[idx]

    def bezier_points(self, pieces: int = 1) -> FloatArray:
        """Bernstein points of ``pieces`` equal parts of each segment.

        Shape ``(num_seg * pieces, degree + 1, dim)``, in time order; part ``i`` spans
        ``[i, i + 1] * duration / (num_seg * pieces)``.
        """
        mats = bezier_matrices(self.degree, self.num_seg, pieces)
        pts = np.einsum("jsab,jbd->jsad", mats, self.segment_ctrl())
        return pts.reshape(self.num_seg * pieces, self.degree + 1, -1)


def derivative_ctrl(ctrl: ArrayLike, degree: int, duration: float) -> FloatArray:
    """Control points of the derivative of a clamped uniform B-spline (see :meth:`BSpline.derivative`)."""
    return BSpline(ctrl, degree, duration).derivative().ctrl


def _check_shape_args(degree: int, num_seg: int) -> None:
    if degree < 0:
        raise ValueError(f"degree must be >= 0, got {degree}")
    if num_seg < 1:
        raise ValueError(f"num_seg must be >= 1 (control points must exceed the degree), got {num_seg}")
