"""The fastest stop on the goal in DESIGN section 3's encoding, against evenly spaced points.

    python docs/results/checks/s26/brake.py

One axis, limits 2 / 10 / 30 (v / a / j, on the control points of the derivative splines, as the
expert and the deconfliction hold them). From 2 m/s at zero acceleration, D metres short of the
goal, the plan must stop on it (q7 = q8 = q9 = D). For each duration T a linear program asks
whether some q3..q6 keep every limit; bisection finds the shortest T. "evenly" puts q3..q7 evenly
between q2 and the goal instead (equal velocity control points V2..V6, the stop in the last two
segments: ``direct.py``'s copies). Prints both durations per D and the optimal profiles at 1 m
and 2 m (the shapes of ``stops.py``'s family).
"""

import numpy as np
from scipy.optimize import linprog

from primer_env.core.trajectory import FlatState, start_ctrl

V, A, J = 2.0, 10.0, 30.0


def derivative_maps(duration: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Control points of the velocity, acceleration and jerk splines from the 10 position ones."""
    h = duration / 7
    knots = np.r_[np.zeros(3), np.arange(8) * h, np.full(3, duration)]

    def diff(n: int, t: np.ndarray, p: int) -> np.ndarray:
        m = np.zeros((n - 1, n))
        for i in range(n - 1):
            s = p / (t[i + p + 1] - t[i + 1])
            m[i, i], m[i, i + 1] = -s, s
        return m

    d1 = diff(10, knots, 3)
    d2 = diff(9, knots[1:-1], 2) @ d1
    return d1, d2, diff(8, knots[2:-2], 1) @ d2


def start(duration: float, v0: float) -> np.ndarray:
    q, _ = start_ctrl(FlatState(np.zeros(3), np.array([v0, 0, 0]), np.zeros(3), 0.0, 0.0), duration)
    return q[:, 0]


def profile(duration: float, v0: float, dist: float) -> np.ndarray | None:
    """Control points q0..q9 of a plan within the limits, or None."""
    fixed, maps = start(duration, v0), derivative_maps(duration)
    a_ub, b_ub = [], []
    for m, limit in zip(maps, (V, A, J), strict=True):
        known = m[:, :3] @ fixed + m[:, 7:].sum(1) * dist
        a_ub += [m[:, 3:7], -m[:, 3:7]]
        b_ub += [limit - known, limit + known]
    res = linprog(np.zeros(4), A_ub=np.vstack(a_ub), b_ub=np.concatenate(b_ub), bounds=[(None, None)] * 4)
    return np.r_[fixed, res.x, dist, dist, dist] if res.status == 0 else None


def evenly_ok(duration: float, v0: float, dist: float) -> bool:
    fixed = start(duration, v0)
    q = np.r_[fixed, fixed[2] + np.arange(1, 6) / 5 * (dist - fixed[2]), dist, dist]
    maps = derivative_maps(duration)
    return all(np.all(np.abs(m @ q) <= limit + 1e-9) for m, limit in zip(maps, (V, A, J), strict=True))


def shortest(ok, v0: float, dist: float) -> float:
    lo, hi = 0.3, 6.0
    if not ok(hi, v0, dist):
        return np.inf
    for _ in range(40):
        mid = (lo + hi) / 2
        lo, hi = (lo, mid) if ok(mid, v0, dist) else (mid, hi)
    return hi


for dist in (0.75, 1.0, 1.5, 2.0, 3.0):
    best = shortest(lambda t, v, d: profile(t, v, d) is not None, 2.0, dist)
    print(f"{dist:.2f} m short of the goal, from 2 m/s: fastest T = {best:.3f} s, "
          f"evenly spaced T = {shortest(evenly_ok, 2.0, dist):.3f} s")  # fmt: skip
for dist in (1.0, 2.0):
    duration = shortest(lambda t, v, d: profile(t, v, d) is not None, 2.0, dist) * 1.0001
    q = profile(duration, 2.0, dist)
    vel = derivative_maps(duration)[0] @ q
    print(f"fastest stop from {dist:.0f} m: velocity control points {np.round(vel, 2).tolist()}")
