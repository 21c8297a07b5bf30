"""The environment's settings, validated in one place.

:class:`EnvConfig` holds every constructor argument of :class:`primer_env.env.UAVSwarmEnv`; a bad
value raises ``ValueError`` naming the field and what it accepts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from primer_env.bounds import RANGES, check, check_memory, commit_window, start_clearance
from primer_env.core.camera import Camera
from primer_env.core.metrics import DynamicLimits
from primer_env.core.perception import PERCEPTION_MODES
from primer_env.core.vehicle import CAMERA, DRONE_SIZE, LIMITS
from primer_env.scenarios import SCENARIOS, counts

LATENCY_MODES = ("fixed", "measured")


@dataclass(frozen=True)
class EnvConfig:
    """Settings of the UAV swarm environment (units: m, s, rad unless named otherwise).

    Scenario:
        scenario: ``"position_exchange"``, ``"single_trefoil"`` or ``"random"``.
        num_drones: number of drones (``None``: the scenario's default).
        num_obstacles: number of trefoil obstacles (``None``: the scenario's default).
        radius: circle radius of the position exchange.
        flight_height: nominal flight altitude.
        obstacle_size: full edge of the cubic obstacle boxes.
        drone_size: full edge of the cubic drone box.
        max_obstacles / max_agents: observation slots (``None``: max(4, count)).
    Time:
        sim_dt: simulation step for dynamics, sensing and metrics.
        decision_dt: time advanced by one ``step()`` (a multiple of ``sim_dt``).
        max_time: episode time limit (truncation).
        max_cycles: optional limit on ``step()`` calls (truncation; PettingZoo convention).
    Planning cycle:
        latency_mode: ``"fixed"`` (plans become available ``compute_latency`` after the decision)
            or ``"measured"`` (after the wall-clock time the caller reports).
        compute_latency: the fixed latency.
        lookahead_min / lookahead_factor / lookahead_max: the replanning point A lies
            ``clip(factor * (last latency + delta_max), min, max)`` ahead.
        delta_max: bound of the random communication delay (and the delay-check length).
        deconfliction: run Robust MADER's check and delay check.
        backoff_steps: each drone's first decision, and its next decision after a reverted plan,
            waits a random 0..backoff_steps steps: the drones' own phases, which break the
            livelock of drones that keep proposing conflicting plans in lockstep.
    Sensing:
        perception: ``"tracking"`` or ``"oracle"``; detection_noise: detection sigma;
        detection_rate: camera frames per second used for detections (a divisor of 1 / sim_dt);
        share_obstacles: share tracks between drones; share_period: seconds between shares
            (0.1 s, every decision step: with 0.5 s twice as many 3 + 2 exchanges failed).
        track_growth: m/s by which each half edge of a tracked obstacle's box grows in the
            observation with the age of its track (the time since the detection its prediction
            rests on): the uncertainty of an obstacle the camera has lost. ``0`` (the default)
            reports the true box; the encoding clips edges at ``BOX_SCALE`` (3 m).
        loc_error_sigma: drift rate of the localization error (m / sqrt(s));
        loc_error_bound: per-axis bound of that error (0 disables it).
        fov_x_deg / fov_y_deg / fov_depth: the camera frustum.
    Limits and episode end:
        v_max / a_max / j_max / yaw_rate_max: dynamic limits (metrics, violation penalty).
        goal_tolerance: arrival radius; terminate_on_collision: end the episode at a collision.
    Rewards (per drone per step):
        reward_progress * (reduction of goal distance) + reward_arrival (once)
        + reward_collision (if in collision) + reward_violation * (fraction of violating samples)
        + reward_fov * (fraction of samples with an obstacle in view).
    """

    scenario: str = "position_exchange"
    num_drones: int | None = None
    num_obstacles: int | None = None
    radius: float = 3.0
    flight_height: float = 1.0
    obstacle_size: float = 0.5
    drone_size: float = DRONE_SIZE
    max_obstacles: int | None = None
    max_agents: int | None = None
    sim_dt: float = 0.01
    decision_dt: float = 0.1
    max_time: float = 30.0
    max_cycles: int | None = None
    latency_mode: str = "fixed"
    compute_latency: float = 0.05
    lookahead_min: float = 0.2
    lookahead_factor: float = 2.5
    lookahead_max: float = 2.0
    delta_max: float = 0.05
    deconfliction: bool = True
    backoff_steps: int = 2
    perception: str = "tracking"
    detection_noise: float = 0.02
    detection_rate: float = 20.0
    share_obstacles: bool = True
    share_period: float = 0.1
    track_growth: float = 0.0
    loc_error_sigma: float = 0.02
    loc_error_bound: float = 0.05
    fov_x_deg: float = CAMERA.fov_x_deg
    fov_y_deg: float = CAMERA.fov_y_deg
    fov_depth: float = CAMERA.depth
    v_max: float = LIMITS.v
    a_max: float = LIMITS.a
    j_max: float = LIMITS.j
    yaw_rate_max: float = LIMITS.yaw_rate
    goal_tolerance: float = 0.5
    terminate_on_collision: bool = True
    reward_progress: float = 1.0
    reward_arrival: float = 10.0
    reward_collision: float = -10.0
    reward_violation: float = -0.1
    reward_fov: float = 0.05

    def __post_init__(self) -> None:
        if self.scenario not in SCENARIOS:
            raise ValueError(f"scenario must be one of {sorted(SCENARIOS)}, got {self.scenario!r}")
        _positive(
            self,
            "radius",
            "flight_height",
            "obstacle_size",
            "drone_size",
            "sim_dt",
            "decision_dt",
            "max_time",
            "lookahead_factor",
            "fov_depth",
            "v_max",
            "a_max",
            "j_max",
            "yaw_rate_max",
            "goal_tolerance",
            "lookahead_max",
        )
        _non_negative(
            self,
            "share_period",
            "track_growth",
            "compute_latency",
            "lookahead_min",
            "delta_max",
            "detection_noise",
            "loc_error_sigma",
            "loc_error_bound",
        )
        for name in sorted(RANGES.keys() & {f.name for f in fields(self)}):
            check("", name, getattr(self, name))
        for name in ("deconfliction", "share_obstacles", "terminate_on_collision"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be true or false, got {getattr(self, name)!r}")
        if (
            not isinstance(self.backoff_steps, int)
            or isinstance(self.backoff_steps, bool)
            or self.backoff_steps < 0
        ):
            raise ValueError(f"backoff_steps must be an integer >= 0, got {self.backoff_steps!r}")
        for name in ("num_drones", "num_obstacles", "max_obstacles", "max_agents", "max_cycles"):
            val = getattr(self, name)
            if val is not None and (not isinstance(val, int) or isinstance(val, bool)):
                raise ValueError(f"{name} must be an integer or None, got {val!r}")
        if self.num_drones is not None and self.num_drones < 1:
            raise ValueError(f"num_drones must be >= 1, got {self.num_drones}")
        if self.num_obstacles is not None and self.num_obstacles < 0:
            raise ValueError(f"num_obstacles must be >= 0, got {self.num_obstacles}")
        for name in ("max_obstacles", "max_agents", "max_cycles"):
            val = getattr(self, name)
            if val is not None and val < 1:
                raise ValueError(f"{name} must be >= 1 or None, got {val}")
        _finite(self, "detection_rate")
        every = 1.0 / (self.detection_rate * self.sim_dt) if self.detection_rate > 0 else 0.0
        if self.detection_rate <= 0 or abs(every - round(every)) > 1e-9 or round(every) < 1:
            raise ValueError(
                f"detection_rate must be > 0 Hz with 1/(detection_rate * sim_dt) a whole number, "
                f"got {self.detection_rate}"
            )
        steps = self.decision_dt / self.sim_dt
        if abs(steps - round(steps)) > 1e-9 or round(steps) < 1:
            raise ValueError(
                f"decision_dt must be a positive multiple of sim_dt={self.sim_dt}, got {self.decision_dt}"
            )
        if self.lookahead_max < self.lookahead_min:
            raise ValueError(
                f"lookahead_max must be >= lookahead_min={self.lookahead_min}, got {self.lookahead_max}"
            )
        if self.perception not in PERCEPTION_MODES:
            raise ValueError(f"perception must be one of {PERCEPTION_MODES}, got {self.perception!r}")
        if self.latency_mode not in LATENCY_MODES:
            raise ValueError(f"latency_mode must be one of {LATENCY_MODES}, got {self.latency_mode!r}")
        for name in ("fov_x_deg", "fov_y_deg"):
            if not 0.0 < getattr(self, name) < 180.0:
                raise ValueError(f"{name} must be in (0, 180) degrees, got {getattr(self, name)}")
        for name in (
            "reward_progress",
            "reward_arrival",
            "reward_collision",
            "reward_violation",
            "reward_fov",
        ):
            _finite(self, name)
        self._check_together()

    def _check_together(self) -> None:
        """Checks between fields (:mod:`primer_env.bounds`): the drones start apart, a plan can
        commit, the envs fit in memory."""
        num_drones, _ = counts(self)
        if self.scenario == "position_exchange":
            start_clearance(num_drones, self.radius, self.drone_size, self.loc_error_bound)
        commit_window(
            self.latency_mode, self.compute_latency, self.delta_max, self.lookahead(self.compute_latency),
            self.lookahead_max,
        )  # fmt: skip
        check_memory("num_drones", num_drones)

    def lookahead(self, latency: float | np.ndarray) -> float | np.ndarray:
        """How far ahead of a decision its replanning point A lies after a plan took ``latency``
        (s, a number or an array of them; whole simulation steps)."""
        raw = self.lookahead_factor * (latency + self.delta_max)
        raw = np.minimum(np.maximum(raw, self.lookahead_min), self.lookahead_max)
        return np.ceil(raw / self.sim_dt - 1e-9) * self.sim_dt

    @property
    def camera(self) -> Camera:
        """The drones' camera."""
        return Camera(self.fov_x_deg, self.fov_y_deg, self.fov_depth)

    @property
    def limits(self) -> DynamicLimits:
        """The drones' dynamic limits."""
        return DynamicLimits(self.v_max, self.a_max, self.j_max, self.yaw_rate_max)

    @classmethod
    def from_kwargs(cls, **kwargs: object) -> EnvConfig:
        """Build from keyword arguments; an unknown name raises ``ValueError`` listing the valid ones."""
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(kwargs) - names)
        if unknown:
            raise ValueError(f"unknown environment argument(s) {unknown}; accepted: {sorted(names)}")
        return cls(**kwargs)  # type: ignore[arg-type]

    @property
    def substeps(self) -> int:
        return round(self.decision_dt / self.sim_dt)


def _finite(cfg: EnvConfig, name: str) -> None:
    val = getattr(cfg, name)
    if isinstance(val, bool) or not isinstance(val, (int, float)) or not math.isfinite(val):
        raise ValueError(f"{name} must be a finite number, got {val!r}")


def _positive(cfg: EnvConfig, *names: str) -> None:
    for name in names:
        _finite(cfg, name)
        if getattr(cfg, name) <= 0:
            raise ValueError(f"{name} must be > 0, got {getattr(cfg, name)}")


def _non_negative(cfg: EnvConfig, *names: str) -> None:
    for name in names:
        _finite(cfg, name)
        if getattr(cfg, name) < 0:
            raise ValueError(f"{name} must be >= 0, got {getattr(cfg, name)}")
