"""Episode metrics, docs/environment.md#metrics (one implementation for the env and the benchmark).

Sampled at every simulation step of one episode; nothing is carried across episodes (build a new
:class:`EpisodeMetrics` per episode).

- ``compute_time_median_ms`` / ``_mean_ms``: wall time of each replanning call reported to the env.
- ``success``: every drone within ``goal_tolerance`` of its goal before the time limit and no
  collision (box overlap, true positions, drone-drone or drone-obstacle).
- ``travel_time``: time at which the last drone arrived; if not all arrived, the elapsed time.
- ``fov_rate``: among samples where some obstacle is within the camera's depth range, the fraction
  where at least one such obstacle is inside the frustum (per drone-sample).
- ``max_cont_fov_frames``: longest run of consecutive in-view samples, in frames of
  ``frame_dt`` (0.1 s, the rate the original's bags were analysed at), averaged over drones.
- ``transl_violation_rate`` / ``yaw_violation_rate``: fraction of drone-samples where some axis of
  v, a or j exceeds its limit, or |yaw rate| exceeds its limit, by more than :data:`VIOLATION_TOL`
  (relative). Both signs count.
- ``plans_committed`` / ``plans_reverted`` / ``plans_late``: outcomes of the replanning cycles.
- ``collisions_*``: colliding pair-samples (a pair in collision during one sample counts once).
  ``collisions_stale_track`` counts the drone-obstacle ones in which the drone's track of that
  obstacle rested on a detection more than :data:`STALE_TRACK_AGE` old (its own or a teammate's),
  or it had none: collisions with what the camera had lost, the hazard a limited field of view
  brings (always 0 with ``perception="oracle"``).
- ``cost``: the expert cost (:mod:`primer_env.core.cost`) of each drone's executed trajectory,
  averaged over drones; ``cost_<term>`` are its weighted terms (``jerk``, ``yaw``, ``fov``,
  ``final``, ``time``; they sum to ``cost``). ``final`` is measured where the episode ends, so
  with one drone it reflects how fast the drone enters the ``goal_tolerance`` sphere in the last
  step (the episode ends at the end of the step in which the last drone arrived).
  ``acc_integral`` and ``jerk_integral`` are ``int |a| dt`` and ``int |j| dt``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

from primer_env.core.cost import CostWeights

#: Relative tolerance above a limit before a sample counts as a violation.
VIOLATION_TOL = 1e-2
#: Track age (s) beyond which a drone-obstacle collision counts as one with a stale track: ten
#: camera frames at the default 20 Hz, where a tracked obstacle in view is at most 0.05 s old.
STALE_TRACK_AGE = 0.5

METRIC_KEYS = (
    "success",
    "travel_time",
    "all_arrived",
    "collisions_drone_drone",
    "collisions_drone_obstacle",
    "collisions_stale_track",
    "fov_rate",
    "max_cont_fov_frames",
    "transl_violation_rate",
    "yaw_violation_rate",
    "compute_time_median_ms",
    "compute_time_mean_ms",
    "num_replans",
    "cost",
    "cost_jerk",
    "cost_yaw",
    "cost_fov",
    "cost_final",
    "cost_time",
    "acc_integral",
    "jerk_integral",
    "duration",
    "plans_committed",
    "plans_reverted",
    "plans_late",
)


@dataclass(frozen=True)
class DynamicLimits:
    """Per-axis limits (the paper's benchmark values): m/s, m/s^2, m/s^3, rad/s."""

    v: float = 2.0
    a: float = 10.0
    j: float = 30.0
    yaw_rate: float = 6.28

    def __post_init__(self) -> None:
        for name in ("v", "a", "j", "yaw_rate"):
            val = getattr(self, name)
            if not (np.isfinite(val) and val > 0):
                raise ValueError(f"limit {name!r} must be a finite number > 0, got {val}")

    def violations(
        self, v: ArrayLike, a: ArrayLike, j: ArrayLike, yaw_rate: ArrayLike
    ) -> tuple[np.ndarray, np.ndarray]:
        """Translational and yaw violation flags for samples with a trailing axis of 3."""
        return self.stacked_violations(np.stack([v, a, j]), yaw_rate)

    def stacked_violations(self, vaj: ArrayLike, yaw_rate: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`violations` of v, a and j stacked on a leading axis, ``(3, ..., 3)``."""
        vaj = np.asarray(vaj)
        limits = self.tolerated()
        transl = (np.abs(vaj) > limits[:3].reshape(3, *[1] * (vaj.ndim - 1))).any(axis=(0, -1))
        return transl, np.abs(np.asarray(yaw_rate)) > limits[3]

    def tolerated(self) -> np.ndarray:
        """The v, a, j and yaw-rate limits with the tolerance :data:`VIOLATION_TOL`: a sample
        exceeds a limit when its magnitude is strictly above these."""
        tol = 1.0 + VIOLATION_TOL
        return np.array([self.v * tol, self.a * tol, self.j * tol, self.yaw_rate * tol])


class EpisodeMetrics:
    """Accumulates one episode's samples for ``num_drones`` drones.

    Args:
        num_drones: number of drones.
        goals: goal positions, shape ``(num_drones, 3)``.
        dt: the simulation step (seconds per sample).
        limits: dynamic limits for the violation rates.
        weights: cost weights for the executed-trajectory cost.
        frame_dt: length of one "frame" for ``max_cont_fov_frames``.
    """

    def __init__(
        self,
        num_drones: int,
        goals: ArrayLike,
        dt: float,
        limits: DynamicLimits,
        weights: CostWeights,
        frame_dt: float = 0.1,
    ) -> None:
        n = num_drones
        self.n = n
        self.goals = np.asarray(goals, float)
        self.dt = float(dt)
        self.limits = limits
        self.weights = weights
        self.frame_dt = frame_dt
        self.samples = 0
        self.range_count = np.zeros(n)
        self.view_count = np.zeros(n)
        self.run = np.zeros(n)
        self.max_run = np.zeros(n)
        self.transl_viol = np.zeros(n)
        self.yaw_viol = np.zeros(n)
        self.jerk_sq = np.zeros(n)
        self.yaw_acc_sq = np.zeros(n)
        self.fov_int = np.zeros(n)
        self.acc_abs = np.zeros(n)
        self.jerk_abs = np.zeros(n)
        self.collisions_dd = 0
        self.collisions_do = 0
        self.collisions_stale = 0
        self.compute_times: list[float] = []
        self.outcomes = {"committed": 0, "reverted": 0, "late": 0}
        self.arrival = np.full(n, np.nan)
        self.t_end = 0.0
        self.final_pos = np.zeros((n, 3))

    def record(
        self,
        t: ArrayLike,
        p: ArrayLike,
        a: ArrayLike,
        j: ArrayLike,
        transl_violation: ArrayLike,
        yaw_violation: ArrayLike,
        yaw_acc: ArrayLike,
        in_range: ArrayLike,
        in_view: ArrayLike,
        fov_integrand: ArrayLike,
        collisions_dd: int,
        collisions_do: int,
        collisions_stale: int = 0,
    ) -> None:
        """Add ``k`` samples: per-drone arrays with leading shape ``(k, n)``; ``collisions_stale``
        is the part of ``collisions_do`` with a stale track (see the module docstring).

        The violation flags come from :meth:`DynamicLimits.violations` (the caller needs them too).
        """
        t = np.atleast_1d(t)
        self.samples += len(t)
        self.t_end = float(t[-1])
        self.final_pos = np.asarray(p)[-1]
        f64 = np.float64
        _accumulate(
            np.ascontiguousarray(transl_violation, np.bool_),
            np.ascontiguousarray(yaw_violation, np.bool_),
            np.ascontiguousarray(in_range, np.bool_),
            np.ascontiguousarray(in_view, np.bool_),
            np.ascontiguousarray(a, f64),
            np.ascontiguousarray(j, f64),
            np.ascontiguousarray(yaw_acc, f64),
            np.ascontiguousarray(fov_integrand, f64),
            self.dt,
            self.transl_viol, self.yaw_viol, self.range_count, self.view_count, self.run, self.max_run,
            self.jerk_sq, self.yaw_acc_sq, self.fov_int, self.acc_abs, self.jerk_abs,
        )  # fmt: skip
        self.collisions_dd += int(collisions_dd)
        self.collisions_do += int(collisions_do)
        self.collisions_stale += int(collisions_stale)

    def record_compute_time(self, seconds: float) -> None:
        self.compute_times.append(float(seconds))

    def record_outcome(self, outcome: str, count: int = 1) -> None:
        """Count ``count`` finished replanning cycles of one outcome: ``"committed"``,
        ``"reverted"`` or ``"late"``."""
        self.outcomes[outcome] += count

    def record_arrival(self, drone: int, t: float) -> None:
        if np.isnan(self.arrival[drone]):
            self.arrival[drone] = t

    def summary(self) -> dict[str, float]:
        """All metrics as floats (keys :data:`METRIC_KEYS`)."""
        total = max(self.samples, 1)
        arrived = bool(np.all(~np.isnan(self.arrival)))
        travel = float(np.nanmax(self.arrival)) if arrived else self.t_end
        w = self.weights
        final_err = np.sum((self.final_pos - self.goals) ** 2, axis=1)
        terms = {
            "cost_jerk": w.jerk * self.jerk_sq,
            "cost_yaw": w.yaw * self.yaw_acc_sq,
            "cost_fov": w.fov * self.fov_int,
            "cost_final": w.final * final_err,
            "cost_time": np.full(self.n, w.time * travel),
        }
        per_drone_cost = sum(terms.values())
        ranged = self.range_count.sum()
        ct = np.asarray(self.compute_times) * 1e3
        frames = self.max_run * self.dt / self.frame_dt
        return {
            "success": float(arrived and self.collisions_dd == 0 and self.collisions_do == 0),
            "travel_time": travel,
            "all_arrived": float(arrived),
            "collisions_drone_drone": float(self.collisions_dd),
            "collisions_drone_obstacle": float(self.collisions_do),
            "collisions_stale_track": float(self.collisions_stale),
            "fov_rate": float(self.view_count.sum() / ranged) if ranged else 0.0,
            "max_cont_fov_frames": float(frames.mean()),
            "transl_violation_rate": float(self.transl_viol.sum() / (total * self.n)),
            "yaw_violation_rate": float(self.yaw_viol.sum() / (total * self.n)),
            "compute_time_median_ms": float(np.median(ct)) if len(ct) else 0.0,
            "compute_time_mean_ms": float(np.mean(ct)) if len(ct) else 0.0,
            "num_replans": float(len(ct)),
            "cost": float(per_drone_cost.mean()),
            **{key: float(val.mean()) for key, val in terms.items()},
            "acc_integral": float(self.acc_abs.mean()),
            "jerk_integral": float(self.jerk_abs.mean()),
            "duration": self.t_end,
            "plans_committed": float(self.outcomes["committed"]),
            "plans_reverted": float(self.outcomes["reverted"]),
            "plans_late": float(self.outcomes["late"]),
        }


@njit(cache=True)
def _accumulate(
    transl, yawv, in_range, in_view, a, j, yaw_acc, fov, dt,
    transl_viol, yaw_viol, range_count, view_count, run, max_run, jerk_sq, yaw_acc_sq, fov_int, acc_abs,
    jerk_abs,
) -> None:  # fmt: skip
    """:meth:`EpisodeMetrics.record`'s sums over ``k`` samples ``(k, n, ...)``, into the per-drone
    totals. A run of in-view samples continues from the previous call (``run``)."""
    for i in range(transl.shape[1]):
        t_v = y_v = ranged = viewed = 0.0
        jerk = yaw2 = fov_sum = acc = jerk_norm = 0.0
        for s in range(transl.shape[0]):
            t_v += transl[s, i]
            y_v += yawv[s, i]
            ranged += in_range[s, i]
            seen = in_view[s, i] and in_range[s, i]
            viewed += seen
            run[i] = run[i] + 1.0 if seen else 0.0
            max_run[i] = max(max_run[i], run[i])
            jj = j[s, i, 0] * j[s, i, 0] + j[s, i, 1] * j[s, i, 1] + j[s, i, 2] * j[s, i, 2]
            jerk += jj
            yaw2 += yaw_acc[s, i] * yaw_acc[s, i]
            fov_sum += fov[s, i]
            acc += np.sqrt(a[s, i, 0] * a[s, i, 0] + a[s, i, 1] * a[s, i, 1] + a[s, i, 2] * a[s, i, 2])
            jerk_norm += np.sqrt(jj)
        transl_viol[i] += t_v
        yaw_viol[i] += y_v
        range_count[i] += ranged
        view_count[i] += viewed
        jerk_sq[i] += dt * jerk
        yaw_acc_sq[i] += dt * yaw2
        fov_int[i] += dt * fov_sum
        acc_abs[i] += dt * acc
        jerk_abs[i] += dt * jerk_norm
