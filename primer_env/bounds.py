"""The sane ranges of the physical settings, and the checks between settings, in one place.

The env's config (:class:`primer_env.config.EnvConfig`) and the experts' and the student's
(:class:`experts.config.ExpertConfig`) check their fields against :data:`RANGES`, so that a
value no drone of this library can have (a 10 m drone, a 10^12 m flight height, a speed limit
of 10^-9 m/s) stops at once, with the accepted range in the message, instead of flying an
episode that means nothing. The ranges are wide: they bound what the models represent (the
observation encodes boxes up to ``BOX_SCALE`` = 3 m, a plan spans at most ``T_MAX`` = 6 s), not
what the paper used. The checks between fields (:func:`start_clearance`, :func:`commit_window`,
:func:`memory_estimate`) are the env's; docs/results/faults lists the messages.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

from primer_env.core.trajectory import BOX_SCALE, T_MAX


@dataclass(frozen=True)
class Range:
    """A closed range ``[low, high]`` (``low`` open when ``open_low``) with its unit and reason."""

    low: float
    high: float
    unit: str
    why: str
    open_low: bool = False

    def holds(self, value: float) -> bool:
        above = value > self.low if self.open_low else value >= self.low
        return above and value <= self.high

    def text(self) -> str:
        return f"{'(' if self.open_low else '['}{self.low:g}, {self.high:g}] {self.unit}".rstrip()


#: Field name -> its sane range. The names are the env's; the experts' limits use the same ones.
RANGES: dict[str, Range] = {
    "radius": Range(0.0, 1000.0, "m", "the position exchange's circle", open_low=True),
    "flight_height": Range(0.0, 100.0, "m", "a low-altitude multirotor", open_low=True),
    "obstacle_size": Range(0.0, BOX_SCALE, "m", "the observation encodes box edges up to 3 m", open_low=True),
    "drone_size": Range(0.0, 2.0, "m", "a multirotor's box", open_low=True),
    "goal_tolerance": Range(0.0, 5.0, "m", "an arrival radius, not the arena", open_low=True),
    "compute_latency": Range(0.0, T_MAX, "s", "a plan spans at most 6 s"),
    "delta_max": Range(0.0, T_MAX, "s", "a plan spans at most 6 s"),
    "lookahead_max": Range(0.0, T_MAX, "s", "a plan spans at most 6 s", open_low=True),
    "max_time": Range(0.0, 86400.0, "s", "one day", open_low=True),
    "sim_dt": Range(0.0, 0.1, "s", "the dynamics and the sensing need 10 Hz or more", open_low=True),
    "decision_dt": Range(0.0, 1.0, "s", "a replanning cycle", open_low=True),
    "detection_noise": Range(0.0, 1.0, "m", "a camera's detection error"),
    "loc_error_sigma": Range(0.0, 1.0, "m/sqrt(s)", "a state estimator's drift"),
    "loc_error_bound": Range(0.0, 1.0, "m", "a state estimator's error"),
    "track_growth": Range(0.0, 10.0, "m/s", "the growth of a lost track's box"),
    "share_period": Range(0.0, 60.0, "s", "a communication period"),
    "fov_depth": Range(0.0, 100.0, "m", "a depth camera's range", open_low=True),
    "v_max": Range(0.05, 50.0, "m/s", "a multirotor's speed"),
    "a_max": Range(0.5, 100.0, "m/s^2", "a multirotor's acceleration"),
    "j_max": Range(0.5, 2000.0, "m/s^3", "a multirotor's jerk"),
    "yaw_rate_max": Range(0.05, 50.0, "rad/s", "a multirotor's yaw rate"),
    # The planners' own (experts.config.ExpertConfig).
    "margin": Range(0.0, 1.0, "m", "an inflation for estimation errors"),
    "prediction_margin": Range(0.0, 1.0, "m", "an inflation for prediction errors"),
    "planning_radius": Range(0.0, 50.0, "m", "a local planner's reach", open_low=True),
    "deadline": Range(0.0, 3600.0, "s", "one label", open_low=True),
}
#: The experts' names for the limits.
LIMIT_NAMES = {"v": "v_max", "a": "a_max", "j": "j_max", "yaw_rate": "yaw_rate_max"}
#: Bytes of the env's state per pair of drones (its pairwise collision, deconfliction and
#: observation arrays), measured: 148 MB at 256 drones, 558 MB at 512.
BYTES_PER_DRONE_PAIR = 2300


def check(owner: str, name: str, value: float, bound: str | None = None) -> None:
    """Raise ``ValueError`` unless ``value`` lies in ``RANGES[bound or name]``; the message names
    ``owner.name`` (``owner`` '' for the env's own fields)."""
    rng = RANGES[bound or name]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{owner}{name} must be a finite number in {rng.text()}, got {value!r}")
    if not rng.holds(value):
        raise ValueError(f"{owner}{name} must be in {rng.text()} ({rng.why}), got {value:g}")


def start_clearance(num_drones: int, radius: float, drone_size: float, loc_error_bound: float) -> None:
    """Drones on a circle of ``radius`` must start apart: the gap between neighbours must exceed
    their box plus both localization errors, or they begin in collision."""
    if num_drones < 2:
        return
    spacing = 2.0 * radius * math.sin(math.pi / num_drones)
    need = drone_size + 2.0 * loc_error_bound
    if spacing <= need:
        # n drones fit when sin(pi / n) > need / (2 radius), i.e. n < pi / asin(need / (2 radius)).
        fits = math.ceil(math.pi / math.asin(need / (2.0 * radius)) - 1e-9) - 1 if need < 2 * radius else 1
        least = need / (2.0 * math.sin(math.pi / num_drones))
        raise ValueError(
            f"num_drones={num_drones} on a circle of radius={radius:g} m start {spacing:.3g} m apart, within "
            f"drone_size + 2 loc_error_bound = {need:.3g} m of each other (in collision): give radius > "
            f"{least:.3g} m, or at most {fits} drones"
        )


def commit_window(
    latency_mode: str, compute_latency: float, delta_max: float, lookahead: float, lookahead_max: float
) -> None:
    """A plan must be able to commit: its compute time plus the delay check (``delta_max``) must
    end before the replanning point A it starts from, which lies ``lookahead`` ahead (the env's
    lookahead for that latency) and never more than ``lookahead_max``."""
    if latency_mode == "fixed" and compute_latency + delta_max > lookahead + 1e-9:
        raise ValueError(
            f"compute_latency + delta_max = {compute_latency + delta_max:g} s exceeds the {lookahead:g} s "
            f"to the replanning point (lookahead_min/factor/max): no plan could ever commit; keep "
            f"compute_latency + delta_max <= lookahead_max = {lookahead_max:g} s"
        )
    if latency_mode == "measured" and delta_max >= lookahead_max:
        raise ValueError(
            f"delta_max = {delta_max:g} s leaves no time before the replanning point (lookahead_max = "
            f"{lookahead_max:g} s): no plan could ever commit"
        )


def available_memory() -> int | None:
    """Bytes of memory this machine has available now (``None`` where it cannot tell)."""
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def memory_estimate(num_drones: int, copies: int = 1) -> int:
    """Bytes ``copies`` environments of ``num_drones`` drones need (:data:`BYTES_PER_DRONE_PAIR`)."""
    return copies * BYTES_PER_DRONE_PAIR * num_drones * num_drones


def check_memory(what: str, num_drones: int, copies: int = 1) -> None:
    """Raise ``ValueError`` when ``copies`` envs of ``num_drones`` would need more memory than
    this machine has available."""
    need, have = memory_estimate(num_drones, copies), available_memory()
    if have is not None and need > have:
        raise ValueError(
            f"{what}: {copies} environment(s) of {num_drones} drones need about {need / 2**30:.3g} GiB "
            f"({BYTES_PER_DRONE_PAIR} bytes per pair of drones, measured), this machine has "
            f"{have / 2**30:.3g} GiB available; use fewer drones"
        )
