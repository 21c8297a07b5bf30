"""Settings of the PARM / PARM* experts (every weight and limit; see ``configs/expert/*.yaml``)."""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass, field, fields, replace
from typing import TYPE_CHECKING

import numpy as np

from primer_env.bounds import LIMIT_NAMES, check
from primer_env.core.camera import GRAVITY
from primer_env.core.cost import CostWeights
from primer_env.core.metrics import DynamicLimits
from primer_env.core.vehicle import CAMERA, DRONE_SIZE

if TYPE_CHECKING:
    from primer_env.config import EnvConfig

#: m/s^2: the vertical acceleration stays above -MAX_DOWN_ACC, so the thrust never drops below
#: 20 % of hover thrust (a multirotor cannot pull down). The expert's NLP and the selection hold it.
MAX_DOWN_ACC = 0.8 * GRAVITY

VARIANTS = ("parm", "parm_star")
#: The expert's fields that are the drone's physical settings, and the env fields they mirror.
PHYSICAL = {
    "fov_x_deg": "fov_x_deg",
    "fov_y_deg": "fov_y_deg",
    "drone_size": "drone_size",
    "limits.v": "v_max",
    "limits.a": "a_max",
    "limits.j": "j_max",
    "limits.yaw_rate": "yaw_rate_max",
}


def _get(config: object, dotted: str) -> float:
    for part in dotted.split("."):
        config = getattr(config, part)
    return config  # type: ignore[return-value]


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
        limits: per-axis v, a, j and yaw-rate limits (the drone's: :mod:`primer_env.core.vehicle`).
        planning_radius: control points stay within this distance of the start (m).
        drone_size: full edge of the drone's box (m; the drone's).
        margin: extra inflation of every obstacle and drone box (m): the localization-error bounds
            of both sides plus the error of the observation's fitted predictions.
        prediction_margin: further inflation of the obstacles' boxes only (m): room for what the
            tracks' predictions miss. An obstacle is predicted by extrapolating a fit of its noisy
            detections, which misses a trefoil by 0.10 m (median) over the next 0.5 s and 0.30 m
            over 1 s even when the track is fresh; the other drones' trajectories are shared
            exactly and need only ``margin``. ``0`` (the default): 0.05 and 0.1 m did not make
            the student's exchanges measurably safer.
        time_factor: PARM's total time as a multiple of the double-integrator minimum time.
        fov_x_deg / fov_y_deg: the camera's horizontal and vertical fields of view (the drone's).
        elliptic_fov: measure the FOV term in the elliptic cone inscribed in the ``fov_x`` by
            ``fov_y`` frustum (:func:`primer_env.core.cost.fov_stretch`: inside it means inside the
            frustum, and a centred obstacle pays the same). Off by default: the paper's circular
            cone of half-angle ``fov_x / 2``, which leaves the vertical field unused (as the
            original code did), so an obstacle 30 deg above the axis counts as in view although
            the 76 x 47 deg frustum misses it.
        fov_samples: Simpson samples of the FOV integral (odd, >= 3). 29: with 15, IPOPT found
            paths whose FOV term was low at the samples and high between them.
        obstacle_samples: obstacle positions per segment in the separation constraints (each
            inflated by the obstacle's motion over its share of the segment).
        max_iter / max_cpu_time: IPOPT budget per solve (iterations, seconds).
        deadline: wall-clock seconds one ``Expert.solve`` call may take in all, building a new
            problem shape and every guess's solve included (:mod:`experts.deadline`); at the
            deadline the call returns what it has, or status ``timeout``. 10 s: a solve takes
            0.05-1 s, the build of the largest shapes of the paper's scenes about 5 s.
        tol: IPOPT's convergence tolerance.
        solve_processes: processes that solve the guesses side by side (:mod:`experts.solve_pool`);
            ``1`` solves them in this process. A label does not depend on it (the guesses are
            still taken in rank order), only its wall time; a labeling pool that already keeps
            every core busy wants ``1``.
    """

    variant: str = "parm_star"
    num_trajs: int = 1
    extra_guesses: int = 4
    weights: CostWeights = field(default_factory=CostWeights)
    limits: DynamicLimits = field(default_factory=DynamicLimits)
    planning_radius: float = 10.0
    drone_size: float = DRONE_SIZE
    margin: float = 0.15
    prediction_margin: float = 0.0
    time_factor: float = 1.1
    fov_x_deg: float = CAMERA.fov_x_deg
    fov_y_deg: float = CAMERA.fov_y_deg
    elliptic_fov: bool = False
    fov_samples: int = 29
    obstacle_samples: int = 2
    max_iter: int = 200
    max_cpu_time: float = 1.0
    tol: float = 1e-6
    deadline: float = 10.0
    solve_processes: int = 1

    def __post_init__(self) -> None:
        if self.variant not in VARIANTS:
            raise ValueError(f"variant must be one of {VARIANTS}, got {self.variant!r}")
        if not isinstance(self.num_trajs, int) or self.num_trajs < 1:
            raise ValueError(f"num_trajs must be an integer >= 1, got {self.num_trajs!r}")
        positive = ("planning_radius", "drone_size", "time_factor", "max_cpu_time", "tol", "deadline")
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
        if not 0.0 < self.fov_y_deg < 180.0:
            raise ValueError(f"fov_y_deg must be in (0, 180) degrees, got {self.fov_y_deg}")
        if not isinstance(self.elliptic_fov, bool):
            raise ValueError(f"elliptic_fov must be true or false, got {self.elliptic_fov!r}")
        if self.fov_samples < 3 or self.fov_samples % 2 == 0:
            raise ValueError(f"fov_samples must be odd and >= 3 (Simpson's rule), got {self.fov_samples}")
        if not isinstance(self.extra_guesses, int) or self.extra_guesses < 0:
            raise ValueError(f"extra_guesses must be an integer >= 0, got {self.extra_guesses!r}")
        processes = self.solve_processes
        if isinstance(processes, bool) or not isinstance(processes, int) or processes < 1:
            raise ValueError(f"solve_processes must be an integer >= 1, got {processes!r}")
        if self.obstacle_samples < 1 or self.max_iter < 1:
            raise ValueError("obstacle_samples and max_iter must be >= 1")
        for name in ("drone_size", "margin", "prediction_margin", "planning_radius", "deadline"):
            check("", name, getattr(self, name))
        for name, env_name in LIMIT_NAMES.items():
            check("limits.", name, getattr(self.limits, name), bound=env_name)

    @property
    def fov_cone_y(self) -> float | None:
        """The vertical field of the FOV term's cone: ``fov_y_deg`` for the elliptic cone, ``None``
        for the circular one."""
        return self.fov_y_deg if self.elliptic_fov else None

    def physical_mismatches(self, env: EnvConfig) -> dict[str, tuple[float, float]]:
        """The drone's settings (:data:`PHYSICAL`) in which this config differs from ``env``'s:
        ``{expert field: (this value, env value)}``."""
        return {
            name: (mine, theirs)
            for name, env_name in PHYSICAL.items()
            if (mine := _get(self, name)) != (theirs := getattr(env, env_name))
        }

    def for_env(self, env: EnvConfig, keep: Collection[str] = ()) -> ExpertConfig:
        """This config with ``env``'s camera, limits and drone size, except the fields in ``keep``
        (``"fov_x_deg"``, ``"limits.v"``, ...: explicit overrides)."""
        taken = {name: getattr(env, PHYSICAL[name]) for name in PHYSICAL if name not in keep}
        limits = {k.split(".")[1]: v for k, v in taken.items() if k.startswith("limits.")}
        flat = {k: v for k, v in taken.items() if not k.startswith("limits.")}
        return replace(self, limits=replace(self.limits, **limits), **flat)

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


def planning_config(
    config: ExpertConfig | None, env: EnvConfig, overrides: Collection[str] = ()
) -> ExpertConfig:
    """The config a planner plans with in ``env``: ``None`` gives the defaults with the env's
    camera, limits and drone size; a given config must have the env's, except in ``overrides``
    (explicit, logged once per planner by the caller), or ``ValueError`` names the difference."""
    if config is None:
        return ExpertConfig().for_env(env)
    unasked = {k: v for k, v in config.physical_mismatches(env).items() if k not in overrides}
    if unasked:
        differ = ", ".join(f"{k} {mine:g} (env {theirs:g})" for k, (mine, theirs) in unasked.items())
        raise ValueError(
            f"the planner's {differ} differ from the env it flies: build its ExpertConfig with "
            ".for_env(env.unwrapped.config), or pass overrides=(...) to plan for another drone on purpose"
        )
    return config


def override_lines(config: ExpertConfig, env: EnvConfig) -> list[str]:
    """One log line per drone setting in which ``config`` plans, on purpose, apart from ``env``."""
    return [
        f"explicit override: the expert plans with {name}={mine:g}, the env flies {theirs:g}"
        for name, (mine, theirs) in config.physical_mismatches(env).items()
    ]
