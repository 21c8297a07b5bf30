"""Settings of the PARM / PARM* experts (every weight and limit; see ``configs/expert/*.yaml``)."""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from primer_env.core.camera import GRAVITY
from primer_env.core.cost import CostWeights
from primer_env.core.metrics import DynamicLimits

#: m/s^2: the vertical acceleration stays above -MAX_DOWN_ACC, so the thrust never drops below
#: 20 % of hover thrust (a multirotor cannot pull down). The expert's NLP and the selection hold it.
MAX_DOWN_ACC = 0.8 * GRAVITY

VARIANTS = ("parm", "parm_star")


@dataclass(frozen=True)
class ExpertConfig:
    """PARM / PARM* settings.

    Args:
        variant: ``"parm"`` (fixed total time and separating planes) or ``"parm_star"`` (both
            optimized).
        num_trajs: how many distinct solutions a label holds (the paper's "# trajs": 1 or 6); as
            many initial guesses are solved.
        extra_guesses: further guesses tried (in rank order) when some of those fail.
        weights: the cost weights (jerk, yaw, fov, final, time).
        limits: per-axis v, a, j and yaw-rate limits.
        planning_radius: control points stay within this distance of the start (m).
        drone_size: full edge of the drone's box (m).
        margin: extra inflation of every obstacle and drone box (m): the localization-error bounds
            of both sides plus the error of the observation's fitted predictions.
        prediction_margin: further inflation of the obstacles' boxes only (m): room for what the
            tracks' predictions miss. An obstacle is predicted by extrapolating a fit of its noisy
            detections, which misses a trefoil by 0.10 m (median) over the next 0.5 s and 0.30 m
            over 1 s even when the track is fresh; the other drones' trajectories are shared
            exactly and need only ``margin``. ``0`` (the default): 0.05 and 0.1 m did not make
            the student's exchanges measurably safer.
        time_factor: PARM's total time as a multiple of the double-integrator minimum time.
        fov_x_deg: the camera's horizontal field of view (the FOV cost's cone).
        fov_y_deg: the camera's vertical field of view, or ``None`` (the default). ``None`` gives
            the paper's circular cone of half-angle ``fov_x / 2``, which leaves the
            vertical field unused (as the original code did): an obstacle 30 deg above the
            camera axis counts as in view although the 76 x 47 deg frustum misses it. A value
            gives the elliptic cone inscribed in the ``fov_x`` by ``fov_y`` frustum
            (:func:`primer_env.core.cost.fov_stretch`): inside it means inside the frustum, and a
            centred obstacle pays the same as with the circular cone.
        fov_samples: Simpson samples of the FOV integral (odd, >= 3). 29: with 15, IPOPT found
            paths whose FOV term was low at the samples and high between them.
        obstacle_samples: obstacle positions per segment in the separation constraints (each
            inflated by the obstacle's motion over its share of the segment).
        max_iter / max_cpu_time: IPOPT budget per solve (iterations, seconds).
        tol: IPOPT's convergence tolerance.
    """

    variant: str = "parm_star"
    num_trajs: int = 1
    extra_guesses: int = 4
    weights: CostWeights = field(default_factory=CostWeights)
    limits: DynamicLimits = field(default_factory=DynamicLimits)
    planning_radius: float = 10.0
    drone_size: float = 0.2
    margin: float = 0.15
    prediction_margin: float = 0.0
    time_factor: float = 1.1
    fov_x_deg: float = 76.0
    fov_y_deg: float | None = None
    fov_samples: int = 29
    obstacle_samples: int = 2
    max_iter: int = 200
    max_cpu_time: float = 1.0
    tol: float = 1e-6

    def __post_init__(self) -> None:
        if self.variant not in VARIANTS:
            raise ValueError(f"variant must be one of {VARIANTS}, got {self.variant!r}")
        if not isinstance(self.num_trajs, int) or self.num_trajs < 1:
            raise ValueError(f"num_trajs must be an integer >= 1, got {self.num_trajs!r}")
        positive = ("planning_radius", "drone_size", "time_factor", "max_cpu_time", "tol")
        for name in positive:
            val = getattr(self, name)
            if not (np.isfinite(val) and val > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {val!r}")
        for name in ("margin", "prediction_margin"):
            val = getattr(self, name)
            if not (np.isfinite(val) and val >= 0):
                raise ValueError(f"{name} must be a finite number >= 0 m, got {val!r}")
        if self.time_factor < 1.0:
            raise ValueError(
                f"time_factor must be >= 1 (a multiple of the minimum time), got {self.time_factor}"
            )
        if not 0.0 < self.fov_x_deg < 180.0:
            raise ValueError(f"fov_x_deg must be in (0, 180) degrees, got {self.fov_x_deg}")
        if self.fov_y_deg is not None and not (
            isinstance(self.fov_y_deg, (int, float))
            and not isinstance(self.fov_y_deg, bool)
            and 0.0 < self.fov_y_deg < 180.0
        ):
            raise ValueError(f"fov_y_deg must be None or in (0, 180) degrees, got {self.fov_y_deg!r}")
        if self.fov_samples < 3 or self.fov_samples % 2 == 0:
            raise ValueError(f"fov_samples must be odd and >= 3 (Simpson's rule), got {self.fov_samples}")
        if not isinstance(self.extra_guesses, int) or self.extra_guesses < 0:
            raise ValueError(f"extra_guesses must be an integer >= 0, got {self.extra_guesses!r}")
        if self.obstacle_samples < 1 or self.max_iter < 1:
            raise ValueError("obstacle_samples and max_iter must be >= 1")

    @classmethod
    def from_dict(cls, data: dict) -> ExpertConfig:
        """Build from a plain mapping (e.g. a Hydra/YAML config); unknown keys raise ``ValueError``."""
        data = dict(data)
        names = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise ValueError(f"unknown expert setting(s) {unknown}; accepted: {sorted(names)}")
        if isinstance(data.get("weights"), dict):
            data["weights"] = CostWeights(**data["weights"])
        if isinstance(data.get("limits"), dict):
            data["limits"] = DynamicLimits(**data["limits"])
        return cls(**data)
