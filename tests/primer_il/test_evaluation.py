"""The summary of evaluated episodes (primer_il.evaluation.summarize)."""

import math

import pytest

from primer_il.evaluation import SUMMARY_KEYS, summarize


def _episode(**values: float) -> dict[str, float]:
    return {**dict.fromkeys(SUMMARY_KEYS, 0.0), "all_arrived": 1.0, **values}


def test_travel_time_is_the_mean_over_the_arrivals():
    crashed = _episode(success=0.0, all_arrived=0.0, travel_time=1.7, cost=900.0)
    slow = _episode(success=1.0, travel_time=7.0, cost=30.0)
    fast = _episode(success=1.0, travel_time=5.0, cost=20.0)
    summary = summarize([crashed, slow, fast])
    assert summary["travel_time"] == 6.0  # the crash at 1.7 s is not a fast flight
    assert summary["success"] == pytest.approx(2 / 3)
    assert summary["cost"] == pytest.approx(950 / 3)  # every episode's, the crash included
    assert (summary["episodes"], summary["arrived"]) == (3.0, 2.0)


def test_travel_time_is_nan_when_no_drone_arrived_and_empty_input_is_refused():
    assert math.isnan(summarize([_episode(all_arrived=0.0, travel_time=2.0)])["travel_time"])
    with pytest.raises(ValueError, match="at least one episode"):
        summarize([])
