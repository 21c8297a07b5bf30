"""Tests of ``primer_env.scenarios``: where each scenario puts the drones, their goals and the
obstacles, and that a seed decides it all."""

from __future__ import annotations

import numpy as np
import pytest

from primer_env.config import EnvConfig
from primer_env.scenarios import DEFAULT_COUNTS, SCENARIOS, counts


def _draw(seed: int = 0, **settings):
    cfg = EnvConfig(**settings)
    return SCENARIOS[cfg.scenario](cfg, np.random.default_rng(seed)), cfg


def test_the_registry_and_the_default_counts():
    assert sorted(SCENARIOS) == sorted(DEFAULT_COUNTS) == ["position_exchange", "random", "single_trefoil"]
    assert counts(EnvConfig(scenario="position_exchange")) == (3, 2)
    assert counts(EnvConfig(scenario="random", num_drones=4, num_obstacles=0)) == (4, 0)


@pytest.mark.parametrize(("drones", "radius"), [(1, 3.0), (3, 3.0), (8, 4.0)])
def test_a_position_exchange_swaps_antipodal_points_on_the_circle(drones, radius):
    scene, cfg = _draw(scenario="position_exchange", num_drones=drones, num_obstacles=5, radius=radius)
    flat = scene.starts[:, :2]
    np.testing.assert_allclose(np.linalg.norm(flat, axis=1), radius)
    np.testing.assert_allclose(scene.goals, scene.starts * [-1, -1, 1])  # the antipodal point, same height
    np.testing.assert_allclose(scene.starts[:, 2], cfg.flight_height)
    facing = np.stack([np.cos(scene.start_yaw), np.sin(scene.start_yaw)], axis=1)
    np.testing.assert_allclose(facing, -flat / radius, atol=1e-12)  # each looks at the centre
    obstacles = scene.obstacles
    assert obstacles.num == 5
    assert np.all(np.linalg.norm(obstacles.center[:, :2], axis=1) <= min(1.0, 0.3 * radius) + 1e-12)
    assert np.all((obstacles.scale >= 1.0) & (obstacles.scale <= 2.0))
    np.testing.assert_allclose(obstacles.size, cfg.obstacle_size)


def test_the_single_trefoil_flies_the_diagonal_past_one_obstacle_near_its_middle():
    scene, _ = _draw(scenario="single_trefoil", flight_height=1.5)
    np.testing.assert_allclose(scene.starts, [[-3.0, -3.0, 1.5]])
    np.testing.assert_allclose(scene.goals, [[3.0, 3.0, 1.5]])
    assert scene.start_yaw[0] == pytest.approx(np.pi / 4)  # facing the goal
    assert scene.obstacles.num == 1 and np.all(np.abs(scene.obstacles.center[0, :2]) <= 0.5)
    with pytest.raises(ValueError, match="1 drone and 1 obstacle"):
        counts(EnvConfig(scenario="single_trefoil", num_drones=2))


@pytest.mark.parametrize("seed", range(20))
def test_random_scenes_start_clear_with_goals_four_to_eight_metres_away(seed):
    scene, cfg = _draw(seed, scenario="random", num_drones=3, num_obstacles=3)
    dist = np.linalg.norm((scene.goals - scene.starts)[:, :2], axis=1)
    assert np.all((dist >= 4.0 - 1e-9) & (dist <= 8.0 + 1e-9))
    gaps = np.linalg.norm(scene.starts[:, None] - scene.starts[None], axis=-1) + 1e9 * np.eye(3)
    assert gaps.min() >= 1.0
    # Every start lies outside each obstacle's knot box, grown by the drone and half a metre.
    o = scene.obstacles
    reach = o.scale * np.array([0.5, 0.6, 0.5]) + o.size / 2 + cfg.drone_size + 0.5
    inside = np.all(np.abs(scene.starts[:, None] - o.center[None]) <= reach[None], axis=-1)
    assert not inside.any()


@pytest.mark.parametrize("scenario", sorted(SCENARIOS))
def test_a_seed_decides_the_scene(scenario):
    a, _ = _draw(7, scenario=scenario)
    b, _ = _draw(7, scenario=scenario)
    c, _ = _draw(8, scenario=scenario)
    np.testing.assert_array_equal(a.obstacles.center, b.obstacles.center)
    np.testing.assert_array_equal(a.obstacles.offset, b.obstacles.offset)
    assert not np.array_equal(a.obstacles.offset, c.obstacles.offset)
