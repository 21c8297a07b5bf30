"""Settings outside their sane physical range, or that contradict each other, stop at once with
the accepted range in the message (primer_env/bounds.py)."""

import pytest

from experts.config import ExpertConfig
from primer_env import bounds
from primer_env.config import EnvConfig
from primer_env.core.metrics import DynamicLimits


@pytest.mark.parametrize(
    ("kwargs", "named"),
    [
        ({"drone_size": 10}, r"drone_size must be in \(0, 2\] m"),
        ({"obstacle_size": 50}, r"obstacle_size must be in \(0, 3\] m"),
        ({"goal_tolerance": 1e6}, r"goal_tolerance must be in \(0, 5\] m"),
        ({"flight_height": 1e12}, r"flight_height must be in \(0, 100\] m"),
        ({"compute_latency": 1e6}, r"compute_latency must be in \[0, 6\] s"),
        ({"loc_error_bound": 100}, r"loc_error_bound must be in \[0, 1\] m"),
        ({"v_max": 1e-9}, r"v_max must be in \[0.05, 50\] m/s"),
        ({"delta_max": 3.0}, "no plan could ever commit"),
        ({"compute_latency": 1.5, "delta_max": 1.0}, "no plan could ever commit"),
        ({"latency_mode": "measured", "delta_max": 2.0}, "no plan could ever commit"),
        ({"num_drones": 40, "radius": 0.3}, r"start 0.0471 m apart.*radius > 1.91 m, or at most 5 drones"),
        ({"scenario": "random", "num_drones": 100_000}, "GiB available"),
        ({"scenario": "single_trefoil", "num_drones": 100_000}, "single_trefoil' has 1 drone"),
    ],
)
def test_an_env_setting_that_cannot_make_sense_is_named_with_its_range(kwargs, named):
    with pytest.raises(ValueError, match=named):
        EnvConfig(**kwargs)


def test_every_default_and_the_paper_settings_lie_in_the_ranges():
    EnvConfig()
    EnvConfig(num_drones=3, radius=3.0)
    EnvConfig(scenario="single_trefoil")
    ExpertConfig()


def test_the_circle_check_says_how_many_drones_fit():
    bounds.start_clearance(5, 0.3, 0.2, 0.05)  # 0.353 m apart: they fit
    with pytest.raises(ValueError, match="at most 5 drones"):
        bounds.start_clearance(6, 0.3, 0.2, 0.05)  # exactly 0.3 m apart: touching


def test_the_memory_estimate_grows_with_pairs_of_drones():
    assert bounds.memory_estimate(512) == 4 * bounds.memory_estimate(256)
    assert bounds.memory_estimate(100, copies=8) == 8 * bounds.memory_estimate(100)


@pytest.mark.parametrize(
    ("kwargs", "named"),
    [
        ({"drone_size": 10}, "drone_size must be in"),
        ({"margin": 5}, r"margin must be in \[0, 1\] m"),
        ({"planning_radius": 1e9}, "planning_radius must be in"),
        ({"deadline": 1e9}, "deadline must be in"),
        ({"limits": DynamicLimits(v=1e-9)}, r"limits.v must be in \[0.05, 50\] m/s"),
    ],
)
def test_an_expert_setting_that_cannot_make_sense_is_named(kwargs, named):
    with pytest.raises(ValueError, match=named):
        ExpertConfig(**kwargs)
