"""PARM's fixed total time: the double integrator's minimum time from the current velocity."""

import numpy as np
import pytest

from experts.guesses import min_time, min_time_from, total_time_guess
from primer_env.core.trajectory import T_MIN


def _simulated(distance: float, v0: float, v_max: float, a_max: float, dt: float = 1e-4) -> float:
    """Time-optimal feedback (brake when the stopping distance reaches the gap) on a fine grid."""
    x, v, t = 0.0, v0, 0.0
    while abs(distance - x) > 1e-3 or abs(v) > 1e-2:
        gap = distance - x
        stopping = v * abs(v) / (2.0 * a_max)
        a = -a_max if stopping >= gap else (a_max if v < v_max else 0.0)
        v = float(np.clip(v + a * dt, -v_max, v_max))
        x += v * dt
        t += dt
    return t


@pytest.mark.parametrize(
    ("distance", "v0"),
    [(6.0, 0.0), (0.5, 2.0), (0.0, 1.5), (0.1, -1.0), (3.0, 1.0), (0.05, 0.0), (4.0, -2.0)],
)
def test_the_minimum_time_matches_a_time_optimal_flight(distance, v0):
    assert min_time_from(distance, v0, 2.0, 10.0) == pytest.approx(
        _simulated(distance, v0, 2.0, 10.0), abs=0.01
    )


def test_from_rest_it_is_the_rest_to_rest_time():
    for distance in (0.1, 0.4, 6.0):
        assert min_time_from(distance, 0.0, 2.0, 10.0) == pytest.approx(min_time(distance, 2.0, 10.0))


def test_parms_time_does_not_depend_on_the_yaw_and_counts_the_velocity():
    ahead, diagonal = np.array([7.0, 0.0, 0.0]), np.array([7.0, 7.0, 0.0]) / np.sqrt(2.0)
    rest = np.zeros(3)
    assert total_time_guess(ahead, rest, 2.0, 10.0, 1.0) == pytest.approx(
        total_time_guess(diagonal, rest, 2.0, 10.0, 1.0)
    )
    # At the goal, flying across at 1.5 m/s: brake (0.15 s, 0.1125 m), then come back.
    across = total_time_guess(np.zeros(3), np.array([0.0, 1.5, 0.0]), 2.0, 10.0, 1.0)
    assert across == pytest.approx(0.15 + min_time(0.1125, 2.0, 10.0)) and across > T_MIN
    # Overshooting a goal 0.5 m ahead at 2 m/s needs no more than braking into it: 0.35 s.
    assert total_time_guess(
        np.array([0.5, 0.0, 0.0]), np.array([2.0, 0.0, 0.0]), 2.0, 10.0, 1.0
    ) == pytest.approx(0.35)
