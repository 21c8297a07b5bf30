"""The PARM / PARM* nonlinear program, built once per problem shape with CasADi and solved by IPOPT.

Decision variables, in frame f (start at the origin, yaw 0): the free position control points
``q3..q7`` and yaw control points ``y2..y7`` of the trajectory of ``primer_env.core.trajectory``
(continuity with the start state and rest at the end are eliminated: ``q0..q2``, ``y0, y1`` follow
from the state and ``T``, and ``q8 = q9 = q7``, ``y8 = y7``). PARM* also optimizes the total time
``T`` and one separating plane ``(n, d)`` per (obstacle or agent slot, segment); PARM takes both as
parameters.

Cost (docs/design.md#the-experts-parm-and-parm):
``c_jerk int |j|^2 + c_yaw int yaw''^2 + c_final |p(T) - G|^2 + c_time T
+ c_fov sum_i int f_i^3`` with ``f_i = cos(fov_x / 2) - cos(angle between the camera axis and obstacle
i)``, summed over every obstacle slot, by Simpson's rule (with ``elliptic_fov``, the angle of
the elliptic cone inscribed in the frustum: :func:`primer_env.core.cost.fov_stretch`). The camera
axis follows from the acceleration and the yaw (thrust along ``a + g e_z``, the Hopf-fibration heading of
``primer_env.core.camera``).

Constraints: velocity, acceleration, jerk and yaw-rate limits on the control points of the
derivative splines (their convex hull contains the derivative); since frame f is rotated
by the drone's yaw, which the observation does not carry, the per-axis world limits are kept by
bounding the horizontal norm and the vertical component (conservative by up to sqrt 2 on the
diagonals, exact along the axes); the vertical acceleration stays above -0.8 g (a multirotor's
thrust cannot point down); control points
within the planning radius, ``T <= 6 s``, and for every slot and segment: the segment's Bernstein
points on one side of its plane (``n.x + d <= -1``) and, for PARM*, the slot's inflated box on the
other (``n.w + d >= 1``) at ``obstacle_samples`` times inside the segment, each box grown by the
slot's motion over its share of the segment; one more plane per slot keeps the end point, where
the trajectory hovers, clear of the slot from ``T`` to the 6 s horizon. Each plane constrains its
own slot only.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from itertools import product

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from experts.config import MAX_DOWN_ACC, ExpertConfig
from primer_env.core.bspline import derivative_ctrl, segment_matrices
from primer_env.core.camera import GRAVITY
from primer_env.core.cost import fov_stretch
from primer_env.core.trajectory import (
    NUM_SEG,
    POS_DEGREE,
    T_MAX,
    T_MIN,
    YAW_DEGREE,
    start_inverse,
)
from primer_env.observation import HORIZON

FloatArray = NDArray[np.float64]
NUM_FREE = 15 + 6  # q3..q7 and y2..y7
PLANE_DIM = 4
PIECES = NUM_SEG + 1  # planes per slot: the segments and the final hover
# IPOPT return statuses -> label statuses.
_STATUS = {
    "Solve_Succeeded": "optimal",
    "Solved_To_Acceptable_Level": "feasible",
    "Infeasible_Problem_Detected": "infeasible",
    "Maximum_CpuTime_Exceeded": "timeout",
    "Maximum_WallTime_Exceeded": "timeout",
}
_CORNERS = np.array(list(product((-1.0, 1.0), repeat=3)))
#: How far the linear relaxation loosens each bound: twice IPOPT's default constraint tolerance
#: (1e-4), so that no point IPOPT could call optimal lies outside the relaxation.
RELAXATION_SLACK = 2e-4
#: Directions of the octagon around a disc constraint (pairs of parallel sides).
_OCTAGON = ((1.0, 0.0), (0.0, 1.0), (np.sqrt(0.5), np.sqrt(0.5)), (np.sqrt(0.5), -np.sqrt(0.5)))


def _derivative_matrices(degree: int) -> dict[int, FloatArray]:
    """Maps from a spline's control points to those of its derivatives (segment duration 1)."""
    n = NUM_SEG + degree
    out, current = {}, np.eye(n)
    for order in range(1, degree + 1):
        current = derivative_ctrl(current, degree - order + 1, float(NUM_SEG))  # columns: dims
        out[order] = current
    return out


_DERIVATIVE = {POS_DEGREE: _derivative_matrices(POS_DEGREE), YAW_DEGREE: _derivative_matrices(YAW_DEGREE)}


@dataclass(frozen=True)
class Solution:
    """One IPOPT run: the decision vector, its cost, the label status and the solver's word."""

    x: FloatArray
    cost: float
    status: str
    return_status: str
    iterations: int
    seconds: float


def _spline_at(coeffs: ca.SX, t: ca.SX) -> ca.SX:
    """Position (3,) at time ``t`` of a cubic clamped B-spline over [0, HORIZON], given the power
    coefficients of its segments (``(NUM_SEG * 4, 3)``, ascending powers of the local time, from
    :func:`_power_coefficients`). The coefficients are data: computing them from the control
    points inside the graph would redo that work at every evaluation and in every derivative."""
    s = ca.fmin(ca.fmax(t, 0.0), HORIZON) * (NUM_SEG / HORIZON)
    value = None
    for j in reversed(range(NUM_SEG)):
        c = coeffs[4 * j : 4 * j + 4, :]
        u = s - j
        poly = c[0, :] + u * (c[1, :] + u * (c[2, :] + u * c[3, :]))
        value = poly if value is None else ca.if_else(s < j + 1, poly, value)
    return value.T


def _power_coefficients(ctrl: FloatArray) -> FloatArray:
    """Per-segment power coefficients ``(NUM_SEG * 4, 3)`` of a position spline with control
    points ``(10, 3)``."""
    mats = segment_matrices(POS_DEGREE, NUM_SEG)
    return np.concatenate([mats[j] @ ctrl[j : j + 4] for j in range(NUM_SEG)])


def _camera_axes(acc: ca.SX, yaw: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Body x (the camera axis) and body z (the thrust axis, the camera's up) from the
    acceleration (3,) and yaw, as in ``primer_env.core.camera``."""
    xi = acc + ca.DM([0.0, 0.0, GRAVITY])
    # The small constants keep value and gradient finite at the chart's singularities (no thrust,
    # or thrust straight down), where the camera axis is undefined anyway.
    zb = xi / ca.sqrt(ca.sumsqr(xi) + 1e-9)
    w = ca.vertcat(zb[0], zb[1], 0.0) / (1.0 + zb[2] + 1e-9) + ca.DM([0.0, 0.0, 1.0])
    cy, sy = ca.cos(yaw), ca.sin(yaw)
    return ca.vertcat(cy, sy, 0.0) - (zb[0] * cy + zb[1] * sy) * w, zb


class TrajectoryNLP:
    """The NLP for one variant and slot count, compiled once and reused for every solve.

    Args:
        cfg: the expert settings.
        num_obstacles: obstacle slots (they enter the FOV cost and get planes).
        num_agents: other-drone slots (planes only).
    """

    def __init__(self, cfg: ExpertConfig, num_obstacles: int, num_agents: int) -> None:
        self.cfg = cfg
        self.num_obstacles = num_obstacles
        self.num_agents = num_agents
        self.slots = num_obstacles + num_agents
        self.star = cfg.variant == "parm_star"
        started = time.perf_counter()
        self._build()
        self.build_seconds = time.perf_counter() - started

    # -- problem ---------------------------------------------------------------------------
    def _build(self) -> None:
        cfg, lim, w = self.cfg, self.cfg.limits, self.cfg.weights
        slots = self.slots
        n_planes = slots * PIECES * PLANE_DIM
        # Parameters: start state, goal, per slot its predicted centre (the power coefficients of
        # its segments, 20 x 3), inflated half-extent (3) and per-axis speed bound (3); PARM: T
        # and the planes.
        v0, a0, yd0, goal = ca.SX.sym("v0", 3), ca.SX.sym("a0", 3), ca.SX.sym("yd0"), ca.SX.sym("goal", 3)
        slot_coef = [ca.SX.sym(f"coef{i}", NUM_SEG * 4, 3) for i in range(slots)]
        half = ca.SX.sym("half", slots, 3)
        speed = ca.SX.sym("speed", slots, 3)
        params = [v0, a0, yd0, goal, *[ca.vec(c) for c in slot_coef], ca.vec(half), ca.vec(speed)]
        free = ca.SX.sym("free", NUM_FREE)
        if self.star:
            total_t, planes = ca.SX.sym("T"), ca.SX.sym("planes", n_planes)
            x = ca.vertcat(free, total_t, planes)
        else:
            total_t, planes = ca.SX.sym("T"), ca.SX.sym("planes", n_planes)
            params += [total_t, planes]
            x = free
        p = ca.vertcat(*params)
        self._param_sizes = [int(s.numel()) for s in params]

        h = total_t / NUM_SEG
        # Control points; q0..q2 and y0, y1 from the start state (p0 = 0, yaw0 = 0).
        start = ca.DM(start_inverse(POS_DEGREE, 2))
        rhs = ca.horzcat(ca.DM.zeros(3), v0 * total_t, a0 * total_t**2).T  # (3, 3)
        q_start = ca.mtimes(start, rhs)
        q = [q_start[i, :].T for i in range(3)] + [free[3 * i : 3 * i + 3] for i in range(5)]
        q += [q[-1], q[-1]]
        y_start = ca.mtimes(ca.DM(start_inverse(YAW_DEGREE, 1)), ca.vertcat(0.0, yd0 * total_t))
        y = [y_start[0], y_start[1]] + [free[15 + i] for i in range(6)]
        y += [y[-1]]
        mpos, myaw = segment_matrices(POS_DEGREE, NUM_SEG), segment_matrices(YAW_DEGREE, NUM_SEG)
        pc = [[sum(mpos[j, k, m] * q[j + m] for m in range(4)) for k in range(4)] for j in range(NUM_SEG)]
        yc = [[sum(myaw[j, k, m] * y[j + m] for m in range(3)) for k in range(3)] for j in range(NUM_SEG)]

        g, lbg, ubg = [], [], []
        # Linear constraints implied by the nonlinear ones (each disc lies in its circumscribed
        # octagon, the sphere in its cube): they tighten PARM's linear relaxation, not the NLP.
        implied: list[tuple[ca.SX, float, float]] = []

        def bound(values: list, limit: float) -> None:
            # Frame f is rotated by the drone's (unobserved) yaw, so a per-axis world limit is
            # kept by bounding the horizontal norm (a disc: convex, so control points suffice) and
            # the vertical component.
            for vec in values:
                g.extend([vec[0] ** 2 + vec[1] ** 2, vec[2]])
                lbg.extend([-np.inf, -limit])
                ubg.extend([limit**2, limit])
                for cx, cy in _OCTAGON:
                    implied.append((cx * vec[0] + cy * vec[1], -limit, limit))

        # Dynamic limits on the control points of the derivative splines (their convex hulls
        # contain the derivatives): velocity (9), acceleration (8), jerk (7), yaw rate (8).
        qmat = ca.horzcat(*q).T  # (10, 3)
        for order, limit in ((1, lim.v), (2, lim.a), (3, lim.j)):
            ctrl_d = ca.mtimes(ca.DM(_DERIVATIVE[POS_DEGREE][order]), qmat) / h**order
            bound([ctrl_d[r, :].T for r in range(ctrl_d.shape[0])], limit)
            if order == 2:  # a multirotor cannot pull down: keep the thrust (a + g e_z) upward
                g.append(ctrl_d[:, 2])
                lbg.extend([-MAX_DOWN_ACC] * ctrl_d.shape[0])
                ubg.extend([np.inf] * ctrl_d.shape[0])
        yaw_rate = ca.mtimes(ca.DM(_DERIVATIVE[YAW_DEGREE][1]), ca.vertcat(*y)) / h
        g.append(yaw_rate)
        lbg.extend([-lim.yaw_rate] * yaw_rate.numel())
        ubg.extend([lim.yaw_rate] * yaw_rate.numel())
        for i in range(3, 8):  # the free points (the rest follow the start) in the sphere
            g.append(ca.sumsqr(q[i]))
            lbg.append(-np.inf)
            ubg.append(cfg.planning_radius**2)
            implied.extend((q[i][k], -cfg.planning_radius, cfg.planning_radius) for k in range(3))

        # Separating planes: one per (slot, segment), and one per slot for the hover at the end
        # point from T to the end of the prediction horizon (the env flies it until the next plan).
        for o, j in product(range(slots), range(PIECES)):
            k = (o * PIECES + j) * PLANE_DIM
            n, d = planes[k : k + 3], planes[k + 3]
            if j < NUM_SEG:
                c = pc[j]
                points = (c[0], c[0] + c[1] / 3, c[0] + (2 * c[1] + c[2]) / 3, c[0] + c[1] + c[2] + c[3])
            else:
                points = (q[-1],)
            for b in points:
                g.append(ca.dot(n, b) + d)
                lbg.append(-np.inf)
                ubg.append(-1.0)
            if self.star:  # PARM: planes are data, the obstacle side holds by construction
                samples = cfg.obstacle_samples
                t0, span = (total_t * j / NUM_SEG, h) if j < NUM_SEG else (total_t, HORIZON - total_t)
                grow = half[o, :].T + speed[o, :].T * (span / samples / 2.0)
                for s in range(samples):
                    centre = _spline_at(slot_coef[o], t0 + span * (s + 0.5) / samples)
                    for corner in _CORNERS:
                        g.append(ca.dot(n, centre + ca.DM(corner) * grow) + d)
                        lbg.append(1.0)
                        ubg.append(np.inf)

        # Cost.
        jerk = sum(36.0 * ca.sumsqr(pc[j][3]) for j in range(NUM_SEG)) / h**5
        yaw_acc = sum(4.0 * yc[j][2] ** 2 for j in range(NUM_SEG)) / h**3
        final = ca.sumsqr(q[-1] - goal)
        fov = 0.0
        if self.num_obstacles:
            m = cfg.fov_samples
            simpson = np.ones(m)
            simpson[1:-1:2], simpson[2:-1:2] = 4.0, 2.0
            cos_half = float(np.cos(np.deg2rad(cfg.fov_x_deg) / 2.0))
            stretch = fov_stretch(cfg.fov_x_deg, cfg.fov_cone_y)
            for kk in range(m):
                tau = kk / (m - 1)
                j = min(int(tau * NUM_SEG), NUM_SEG - 1)
                u = tau * NUM_SEG - j
                c = pc[j]
                pos = c[0] + u * (c[1] + u * (c[2] + u * c[3]))
                acc = (2 * c[2] + 6 * c[3] * u) / h**2
                yaw = yc[j][0] + u * (yc[j][1] + u * yc[j][2])
                axis, up = _camera_axes(acc, yaw)
                for o in range(self.num_obstacles):
                    rel = _spline_at(slot_coef[o], tau * total_t) - pos
                    dist2 = ca.sumsqr(rel) + 1e-9
                    if stretch:  # the elliptic cone; without it the graph is the circular cone's
                        dist2 = dist2 + stretch * ca.dot(up, rel) ** 2
                    f = cos_half - ca.dot(axis, rel) / ca.sqrt(dist2)
                    fov += simpson[kk] * f**3
            fov *= total_t / (m - 1) / 3.0
        cost = w.jerk * jerk + w.yaw * yaw_acc + w.final * final + w.time * total_t + w.fov * fov

        self.lbg, self.ubg = np.array(lbg), np.array(ubg)
        self.num_x = int(x.numel())
        self.lbx = np.full(self.num_x, -np.inf)
        self.ubx = np.full(self.num_x, np.inf)
        if self.star:
            self.lbx[NUM_FREE], self.ubx[NUM_FREE] = T_MIN, T_MAX
        opts = {
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "print_time": False,
            "ipopt.max_iter": cfg.max_iter,
            "ipopt.max_cpu_time": cfg.max_cpu_time,
            "ipopt.tol": cfg.tol,
            "ipopt.acceptable_tol": 1e-4,
            "ipopt.mu_strategy": "adaptive",
            "error_on_fail": False,
        }
        g_all = ca.vertcat(*g)
        self.solver = ca.nlpsol(cfg.variant, "ipopt", {"x": x, "p": p, "f": cost, "g": g_all}, opts)
        self.num_g = len(lbg)
        self._relaxation = None if self.star else _LinearRelaxation(g_all, x, p, self.lbg, self.ubg, implied)
        # Evaluators of the cost terms (tests and the FOV comparison use them).
        self.cost_terms = ca.Function("terms", [x, p], [jerk, yaw_acc, final, total_t, fov])

    # -- data ------------------------------------------------------------------------------
    def pack_params(
        self,
        v0: FloatArray,
        a0: FloatArray,
        yaw_rate0: float,
        goal: FloatArray,
        slot_ctrl: FloatArray,
        half: FloatArray,
        speed: FloatArray,
        total_time: float | None = None,
        planes: FloatArray | None = None,
    ) -> FloatArray:
        """The parameter vector, in the order the NLP was built with."""
        parts = [np.ravel(v0), np.ravel(a0), [yaw_rate0], np.ravel(goal)]
        parts += [np.ravel(_power_coefficients(c), order="F") for c in slot_ctrl]  # vec(): by column
        parts += [np.ravel(half, order="F"), np.ravel(speed, order="F")]
        if not self.star:
            if total_time is None or planes is None:
                raise ValueError("PARM needs total_time and planes as data")
            parts += [[total_time], np.ravel(planes)]
        out = np.concatenate([np.asarray(part, float).ravel() for part in parts])
        if out.size != sum(self._param_sizes):
            raise ValueError(
                f"parameter vector has {out.size} entries, the NLP expects {sum(self._param_sizes)}"
            )
        return out

    def initial_point(
        self, free: FloatArray, yaw: float, total_time: float, planes: FloatArray
    ) -> FloatArray:
        """IPOPT's starting point from a guess: the free position control points ``(5, 3)``, one
        yaw for all the yaw control points and, for PARM*, the duration and the planes ``(n, d)``
        (``(slots * PIECES * 4,)``, as :func:`experts.guesses.separating_planes` gives them)."""
        x0 = np.concatenate([np.ravel(free), np.full(6, yaw)])
        return np.concatenate([x0, [total_time], np.ravel(planes)]) if self.star else x0

    def relaxation_feasible(self, params: FloatArray) -> bool:
        """Whether the constraints that are linear in the decision variables can all hold (within
        IPOPT's constraint tolerance, and some); ``False`` proves the problem infeasible, and
        :meth:`solve` need not run. PARM only (its planes and ``T`` are data, so the planes'
        constraints are linear); PARM* always answers ``True``."""
        return self._relaxation is None or self._relaxation.feasible(params)

    def solve(self, x0: FloatArray, params: FloatArray) -> Solution:
        started = time.perf_counter()
        out = self.solver(x0=x0, p=params, lbx=self.lbx, ubx=self.ubx, lbg=self.lbg, ubg=self.ubg)
        seconds = time.perf_counter() - started
        stats = self.solver.stats()
        ret = stats.get("return_status", "unknown")
        if ret == "NonIpopt_Exception_Thrown":
            # CasADi turns a Ctrl-C during IPOPT's iterations into this status and goes on; the
            # problem has no Python callback that could throw anything else, so stop as asked.
            raise KeyboardInterrupt("IPOPT was interrupted")
        x = np.asarray(out["x"]).ravel()
        cost = float(out["f"])
        status = _STATUS.get(ret, "infeasible" if "Infeasible" in ret else "error")
        if status == "feasible" or ret == "Maximum_Iterations_Exceeded":
            # Not converged to tolerance: usable only if every constraint holds.
            gval = np.asarray(out["g"]).ravel()
            viol = max(np.max(self.lbg - gval, initial=0.0), np.max(gval - self.ubg, initial=0.0))
            status = "feasible" if viol <= 1e-6 else "infeasible"
        if not (np.all(np.isfinite(x)) and np.isfinite(cost)):
            status = "error"
        return Solution(x, cost, status, ret, int(stats.get("iter_count", -1)), seconds)


class _LinearRelaxation:
    """The rows of ``g`` that are linear in ``x``, and the ``implied`` linear bounds (``(expr, lo,
    hi)``, each implied by a nonlinear row), as an LP feasibility problem (HiGHS), each bound
    loosened by :data:`RELAXATION_SLACK`. Its feasible set contains the NLP's, so an infeasible
    LP proves the NLP infeasible: PARM's guesses whose fixed planes leave no room for a
    trajectory are refused in about a millisecond, where IPOPT takes 30-250 iterations to say so.
    """

    def __init__(
        self, g: ca.SX, x: ca.SX, p: ca.SX, lbg: FloatArray, ubg: FloatArray,
        implied: list[tuple[ca.SX, float, float]] = (),
    ) -> None:  # fmt: skip
        rows = [r for r in range(g.numel()) if ca.is_linear(g[r], x)]
        extra = [(e, lo, hi) for e, lo, hi in implied if ca.is_linear(e, x)]
        lin = ca.vertcat(g[rows], *[e for e, _, _ in extra])
        self._coefficients = ca.Function(
            "linear_rows", [p], [ca.jacobian(lin, x), ca.substitute(lin, x, ca.DM.zeros(x.numel()))]
        )
        lower = np.concatenate([lbg[rows], [lo for _, lo, _ in extra]])
        upper = np.concatenate([ubg[rows], [hi for _, _, hi in extra]])
        self._lbg, self._ubg = lower - RELAXATION_SLACK, upper + RELAXATION_SLACK
        self._zero = ca.DM.zeros(x.numel())
        shape = {"a": ca.jacobian(lin, x).sparsity(), "h": ca.Sparsity(x.numel(), x.numel())}
        quiet = {"print_time": False, "error_on_fail": False, "highs": {"output_flag": False}}
        self._lp = ca.conic("relaxation", "highs", shape, quiet)

    def feasible(self, params: FloatArray) -> bool:
        a, b = self._coefficients(params)
        offset = np.asarray(b).ravel()
        self._lp(a=a, g=self._zero, lba=self._lbg - offset, uba=self._ubg - offset)
        # Only a proof of infeasibility refuses the guess; any other trouble leaves it to IPOPT.
        return "nfeasible" not in str(self._lp.stats().get("return_status", ""))
