"""How far one plan of DESIGN section 3's encoding can reach, under three velocity bounds.

    python docs/results/checks/s26/reach.py

A plan's velocity is a clamped uniform degree-2 B-spline with 9 control points V0..V8 over 7
segments. From rest (zero velocity and acceleration, which the start state fixes) V0 = V1 = 0, and
at the end at rest (q7 = q8 = q9) V7 = V8 = 0; the displacement is the integral of the velocity.
For one axis, a linear program finds the largest displacement, as a fraction of T * v_max:

- ``hull``: every control point within the limit (what the expert's NLP and the env's
  deconfliction hold; their convex hull holds the velocity);
- ``exact``: the velocity itself within the limit at 2,001 instants (the least conservative
  bound; MINVO's hull lies between the two, so its gain is at most this one's);
- ``hull, from cruise``: the same plan starting at the limit (V0 = V1 = v_max) instead of rest.

Acceleration (a degree-1 spline: its control points are its values at the knots), jerk (constant
per segment) and yaw rate (degree 1) are bounded exactly by their control points already, so the
velocity is the one hull that could be loosened. Printed: the fractions and, for the 1 + 2
exchange's 6 m at 2 m/s, the shortest plan from rest.
"""

import numpy as np
from scipy.optimize import linprog

from primer_env.core.bspline import BSpline

NUM_VEL_CTRL, DEGREE, T = 9, 2, 7.0  # one unit of time per segment
times = np.linspace(0.0, T, 2001)
basis = np.stack([BSpline(np.eye(NUM_VEL_CTRL)[i], DEGREE, T)(times) for i in range(NUM_VEL_CTRL)], axis=1)
# The integral of each basis function (knot span / 3): the displacement is weights @ V.
weights = np.trapezoid(basis, times, axis=0)


def reach(free: list[int], fixed: dict[int, float], exact: bool) -> float:
    """The largest displacement over T with the points in ``fixed`` held, as a fraction of T."""
    offset = sum(weights[i] * v for i, v in fixed.items())
    known = basis[:, list(fixed)] @ np.array(list(fixed.values())) if fixed else 0.0
    if exact:  # -1 <= basis @ V <= 1 at every instant
        a_ub = np.vstack([basis[:, free], -basis[:, free]])
        b_ub = np.concatenate([1.0 - known, 1.0 + known])
        res = linprog(-weights[free], A_ub=a_ub, b_ub=b_ub, bounds=[(None, None)] * len(free))
    else:
        res = linprog(-weights[free], bounds=[(-1.0, 1.0)] * len(free))
    assert res.status == 0, res.message
    return (-res.fun + offset) / T


interior = [2, 3, 4, 5, 6]
rest = {0: 0.0, 1: 0.0, 7: 0.0, 8: 0.0}
cruise = {0: 1.0, 1: 1.0, 7: 0.0, 8: 0.0}
hull, exact = reach(interior, rest, False), reach(interior, rest, True)
print(f"from rest to rest, hull bound:  reach = {hull:.4f} T v_max (5/7 = {5 / 7:.4f})")
print(f"from rest to rest, exact bound: reach = {exact:.4f} T v_max ({100 * (exact / hull - 1):+.2f} %)")
print(f"from cruise to rest, hull bound: reach = {reach(interior, cruise, False):.4f} T v_max")
print(f"6 m at 2 m/s from rest: T >= {6 / (2 * hull):.3f} s (hull), {6 / (2 * exact):.3f} s (exact)")
