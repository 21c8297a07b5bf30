"""Scenarios: where the drones start and go, and how the obstacles fly.

Each scenario is a function ``(config, rng) -> Scenario`` registered in :data:`SCENARIOS`; it is
called at every ``reset`` so obstacle phases, scales and centres are re-randomized per episode.

- ``position_exchange``: drones evenly spaced on a circle of ``radius`` at ``flight_height``,
  facing the centre, each flying to the antipodal point; trefoil centres within 1 m of the circle's
  centre, scales 1-2 m, slowness 3 (period about 19 s), random phase, so obstacles cross the paths.
  The paper's cases: 1 drone + 2 obstacles and 3 drones + 2 obstacles on a 3.0 m circle.
- ``single_trefoil``: one drone flying diagonally (6 m by 6 m) past one trefoil near the
  diagonal's midpoint (the paper's PRIMER vs PARM* comparison).
- ``random``: training episodes: random starts, goals 4-8 m away, obstacles placed across drone
  0's path with random knot parameters, other drones with random starts and goals.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from primer_env.core.obstacles import TrefoilObstacles


class SceneSettings(Protocol):
    """The settings a scenario reads (:class:`primer_env.config.EnvConfig` has them all): this
    module needs no import of the config, which validates its ``scenario`` against :data:`SCENARIOS`."""

    scenario: str
    num_drones: int | None
    num_obstacles: int | None
    radius: float
    flight_height: float
    obstacle_size: float
    drone_size: float


FloatArray = np.ndarray


@dataclass(frozen=True)
class Scenario:
    """Initial conditions of one episode."""

    starts: FloatArray  # (n, 3)
    start_yaw: FloatArray  # (n,)
    goals: FloatArray  # (n, 3)
    obstacles: TrefoilObstacles


DEFAULT_COUNTS = {"position_exchange": (3, 2), "single_trefoil": (1, 1), "random": (1, 2)}


def counts(cfg: SceneSettings) -> tuple[int, int]:
    """Number of drones and obstacles for ``cfg`` (the scenario's defaults where unset)."""
    nd, no = DEFAULT_COUNTS[cfg.scenario]
    nd = nd if cfg.num_drones is None else cfg.num_drones
    no = no if cfg.num_obstacles is None else cfg.num_obstacles
    if cfg.scenario == "single_trefoil" and (nd, no) != (1, 1):
        raise ValueError(
            f"scenario 'single_trefoil' has 1 drone and 1 obstacle, got num_drones={nd}, num_obstacles={no}"
        )
    return nd, no


def _trefoils(rng: np.random.Generator, centers: FloatArray, size: float) -> TrefoilObstacles:
    n = len(centers)
    return TrefoilObstacles(
        center=centers,
        scale=rng.uniform(1.0, 2.0, (n, 3)),
        offset=rng.uniform(0.0, 2.0 * np.pi, n),
        slower=np.full(n, 3.0),
        size=np.full((n, 3), size),
    )


def position_exchange(cfg: SceneSettings, rng: np.random.Generator) -> Scenario:
    nd, no = counts(cfg)
    ang = 2.0 * np.pi * np.arange(nd) / nd
    ring = np.stack([np.cos(ang), np.sin(ang), np.zeros(nd)], axis=1) * cfg.radius
    height = np.array([0.0, 0.0, cfg.flight_height])
    r = np.sqrt(rng.uniform(0.0, 1.0, no)) * min(1.0, 0.3 * cfg.radius)
    phi = rng.uniform(0.0, 2.0 * np.pi, no)
    centers = np.stack([r * np.cos(phi), r * np.sin(phi), np.zeros(no)], axis=1) + height
    return Scenario(
        ring + height,
        np.mod(ang + np.pi, 2 * np.pi),
        -ring + height,
        _trefoils(rng, centers, cfg.obstacle_size),
    )


def single_trefoil(cfg: SceneSettings, rng: np.random.Generator) -> Scenario:
    counts(cfg)
    h = cfg.flight_height
    start, goal = np.array([[-3.0, -3.0, h]]), np.array([[3.0, 3.0, h]])
    center = np.array([[rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), h]])
    return Scenario(start, np.array([np.pi / 4]), goal, _trefoils(rng, center, cfg.obstacle_size))


def random_training(cfg: SceneSettings, rng: np.random.Generator) -> Scenario:
    nd, no = counts(cfg)
    h = cfg.flight_height
    for _ in range(1000):
        starts = np.column_stack([rng.uniform(-4, 4, (nd, 2)), h + rng.uniform(-0.5, 0.5, nd)])
        heading = rng.uniform(0, 2 * np.pi, nd)
        dist = rng.uniform(4.0, 8.0, nd)
        goals = starts + np.column_stack(
            [dist * np.cos(heading), dist * np.sin(heading), rng.uniform(-0.5, 0.5, nd)]
        )
        frac = rng.uniform(0.3, 0.7, no)
        centers = starts[0] + frac[:, None] * (goals[0] - starts[0])
        centers += np.column_stack([rng.uniform(-1, 1, (no, 2)), rng.uniform(-0.3, 0.3, no)])
        obstacles = _trefoils(rng, centers, cfg.obstacle_size)
        if _clear_start(starts, obstacles, cfg):
            yaw = heading + rng.uniform(-0.5, 0.5, nd)
            return Scenario(starts, np.mod(yaw, 2 * np.pi), goals, obstacles)
    raise RuntimeError("could not place a collision-free random start in 1000 tries")


def _clear_start(starts: FloatArray, obstacles: TrefoilObstacles, cfg: SceneSettings) -> bool:
    """Drones at least 1 m apart and 1 m from every obstacle's whole knot bounding box."""
    if len(starts) > 1:
        gaps = np.linalg.norm(starts[:, None] - starts[None], axis=-1)
        if np.min(gaps + np.eye(len(starts)) * 1e9) < 1.0:
            return False
    if obstacles.num == 0:
        return True
    reach = obstacles.scale * np.array([0.5, 0.6, 0.5]) + obstacles.size / 2 + cfg.drone_size
    lo, hi = obstacles.center - reach - 0.5, obstacles.center + reach + 0.5
    inside = np.all((starts[:, None] >= lo[None]) & (starts[:, None] <= hi[None]), axis=-1)
    return not inside.any()


SCENARIOS: dict[str, Callable[[SceneSettings, np.random.Generator], Scenario]] = {
    "position_exchange": position_exchange,
    "single_trefoil": single_trefoil,
    "random": random_training,
}
