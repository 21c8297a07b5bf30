"""Tests of ``primer_env.core.metrics`` (docs/environment.md#metrics) and of the cost it evaluates
(``primer_env.core.cost``, docs/design.md), on small hand-made sample streams.
"""

import math

import numpy as np
import pytest

from primer_env.core.camera import Camera
from primer_env.core.cost import CostWeights, cos_off_axis, fov_rate, fov_stretch, total_cost
from primer_env.core.metrics import METRIC_KEYS, DynamicLimits, EpisodeMetrics

DT = 0.01  # the simulation step: 10 samples per 0.1 s frame


def _metrics(n=2, goals=None, weights=None, limits=None):
    goals = np.zeros((n, 3)) if goals is None else goals
    return EpisodeMetrics(n, goals, DT, limits or DynamicLimits(), weights or CostWeights())


def _record(m, k, t0=0.0, collisions_dd=0, collisions_do=0, **arrays):
    """Record ``k`` samples; every array not given is zero (in_range/in_view: False)."""
    n = m.n
    full = {
        "p": np.zeros((k, n, 3)),
        "v": np.zeros((k, n, 3)),
        "a": np.zeros((k, n, 3)),
        "j": np.zeros((k, n, 3)),
        "yaw_rate": np.zeros((k, n)),
        "yaw_acc": np.zeros((k, n)),
        "in_range": np.zeros((k, n), bool),
        "in_view": np.zeros((k, n), bool),
        "fov_integrand": np.zeros((k, n)),
    }
    full.update({key: np.asarray(val) for key, val in arrays.items()})
    t = t0 + DT * np.arange(1, k + 1)
    # As the environment does: the limits flag the samples, the metrics count them.
    transl, yaw = m.limits.violations(full.pop("v"), full["a"], full["j"], full.pop("yaw_rate"))
    m.record(
        t,
        collisions_dd=collisions_dd,
        collisions_do=collisions_do,
        transl_violation=transl,
        yaw_violation=yaw,
        **full,
    )
    return t


def _column(*runs):
    """A boolean column from ``(value, count)`` runs."""
    return np.concatenate([np.full(count, value, bool) for value, count in runs])


# --- FOV ------------------------------------------------------------------------------------------


def test_fov_rate_counts_only_samples_with_an_obstacle_in_range():
    m = _metrics(n=2)
    in_range = np.stack([_column((True, 4), (False, 6)), _column((False, 10))], axis=1)
    # Drone 0 sees in 3 of its 4 in-range samples, and "sees" out of range (ignored);
    # drone 1 never has an obstacle in range, so its in-view flags do not count.
    in_view = np.stack([_column((True, 1), (False, 1), (True, 8)), _column((True, 10))], axis=1)
    _record(m, 10, in_range=in_range, in_view=in_view)
    assert m.summary()["fov_rate"] == pytest.approx(3 / 4)


def test_fov_rate_without_anything_in_range_is_zero():
    m = _metrics(n=1)
    _record(m, 5)
    assert m.summary()["fov_rate"] == 0.0


def test_max_continuous_fov_frames_in_tenth_seconds_averaged_over_drones():
    m = _metrics(n=2)
    view0 = _column((True, 12), (False, 1), (True, 25), (False, 2))  # longest run: 25 samples
    view1 = _column((False, 30), (True, 10))  # 10 samples
    in_view = np.stack([view0, view1], axis=1)
    _record(m, 40, in_range=np.ones((40, 2), bool), in_view=in_view)
    # 25 samples * 0.01 s = 2.5 frames of 0.1 s; 10 samples = 1 frame; mean 1.75.
    assert m.summary()["max_cont_fov_frames"] == pytest.approx(1.75)


def test_fov_runs_continue_across_record_calls():
    m = _metrics(n=1)
    ones = np.ones((15, 1), bool)
    _record(m, 15, in_range=ones, in_view=ones)
    _record(m, 15, t0=0.15, in_range=ones, in_view=ones)
    assert m.summary()["max_cont_fov_frames"] == pytest.approx(3.0)


# --- dynamic limits -------------------------------------------------------------------------------


def test_violation_rates_count_both_signs_beyond_tolerance():
    lim = DynamicLimits()  # v 2, a 10, j 30, yaw rate 6.28; tolerance 1 % relative
    m = _metrics(n=1, limits=lim)
    k = 10
    v, a, j = np.zeros((k, 1, 3)), np.zeros((k, 1, 3)), np.zeros((k, 1, 3))
    yaw_rate = np.zeros((k, 1))
    v[0, 0] = [-2.1, 0.0, 0.0]  # counts
    v[1, 0] = [0.0, 2.01, 0.0]  # within 1 %: does not count
    a[2, 0] = [0.0, 0.0, -10.2]  # counts
    a[3, 0] = [10.05, 0.0, 0.0]  # within tolerance
    j[4, 0] = [0.0, -31.0, 0.0]  # counts
    j[5, 0] = [30.2, 0.0, 0.0]  # within tolerance
    yaw_rate[:, 0] = [-7.0, 6.3, -6.3, 6.4, -6.34, 0, 0, 0, 0, 0]  # -7 and 6.4 count
    _record(m, k, v=v, a=a, j=j, yaw_rate=yaw_rate)
    s = m.summary()
    assert s["transl_violation_rate"] == pytest.approx(3 / 10)
    assert s["yaw_violation_rate"] == pytest.approx(2 / 10)


def test_violation_rate_is_per_drone_sample():
    m = _metrics(n=2)
    yaw_rate = np.zeros((4, 2))
    yaw_rate[0, 1] = -10.0  # one drone-sample of eight
    _record(m, 4, yaw_rate=yaw_rate)
    assert m.summary()["yaw_violation_rate"] == pytest.approx(1 / 8)


def test_dynamic_limits_violation_flags():
    transl, yaw = DynamicLimits(v=1.0).violations(
        v=[[1.02, 0, 0], [0, 0, -0.5]], a=np.zeros((2, 3)), j=np.zeros((2, 3)), yaw_rate=[0, -7.0]
    )
    np.testing.assert_array_equal(transl, [True, False])
    np.testing.assert_array_equal(yaw, [False, True])


@pytest.mark.parametrize("field", ["v", "a", "j", "yaw_rate"])
@pytest.mark.parametrize("value", [0.0, -1.0, np.nan, np.inf])
def test_dynamic_limits_validation(field, value):
    with pytest.raises(ValueError, match=field):
        DynamicLimits(**{field: value})


# --- success, travel time, compute time -----------------------------------------------------------


def test_success_when_all_arrived_without_collisions():
    m = _metrics(n=2)
    _record(m, 500)
    m.record_arrival(0, 3.0)
    m.record_arrival(1, 4.5)
    m.record_arrival(0, 4.9)  # a later arrival does not move the first one
    s = m.summary()
    assert set(s) == set(METRIC_KEYS)
    assert s["success"] == 1.0 and s["all_arrived"] == 1.0
    assert s["travel_time"] == pytest.approx(4.5)
    assert s["duration"] == pytest.approx(5.0)


def test_no_success_when_a_drone_has_not_arrived():
    m = _metrics(n=2)
    _record(m, 300)
    m.record_arrival(1, 1.0)
    s = m.summary()
    assert s["success"] == 0.0 and s["all_arrived"] == 0.0
    assert s["travel_time"] == pytest.approx(3.0)  # the elapsed time


@pytest.mark.parametrize(("dd", "do"), [(1, 0), (0, 2)])
def test_no_success_with_a_collision(dd, do):
    m = _metrics(n=2)
    _record(m, 10, collisions_dd=dd, collisions_do=do)
    m.record_arrival(0, 0.05)
    m.record_arrival(1, 0.1)
    s = m.summary()
    assert s["all_arrived"] == 1.0 and s["success"] == 0.0
    assert (s["collisions_drone_drone"], s["collisions_drone_obstacle"]) == (dd, do)


def test_compute_time_median_and_mean_in_ms():
    m = _metrics(n=1)
    _record(m, 1)
    for seconds in (0.1, 0.3, 0.2, 1.0):
        m.record_compute_time(seconds)
    s = m.summary()
    assert s["compute_time_median_ms"] == pytest.approx(250.0)
    assert s["compute_time_mean_ms"] == pytest.approx(400.0)
    assert s["num_replans"] == 4.0


def test_no_compute_times_gives_zero():
    m = _metrics(n=1)
    _record(m, 1)
    s = m.summary()
    assert s["compute_time_median_ms"] == 0.0 and s["num_replans"] == 0.0


def test_new_episode_starts_from_zero():
    first = _metrics(n=1)
    _record(first, 10, yaw_rate=np.full((10, 1), 9.0))
    first.record_compute_time(0.5)
    second = _metrics(n=1)
    _record(second, 10)
    s = second.summary()
    assert s["yaw_violation_rate"] == 0.0 and s["num_replans"] == 0.0


def test_executed_cost_terms():
    weights = CostWeights(jerk=1.0, yaw=2.0, fov=3.0, final=4.0, time=0.5)
    m = _metrics(n=1, goals=np.array([[1.0, 0.0, 0.0]]), weights=weights)
    k = 100  # 1 s of samples
    p = np.zeros((k, 1, 3))
    p[-1, 0] = [1.0, 2.0, 0.0]  # final error 2 m
    _record(
        m,
        k,
        p=p,
        j=np.full((k, 1, 3), [3.0, 0.0, 4.0]),
        yaw_acc=np.full((k, 1), 2.0),
        fov_integrand=np.full((k, 1), -0.5),
    )
    m.record_arrival(0, 1.0)
    # 1 s * 25 + 2 * 1 s * 4 + 3 * 1 s * (-0.5) + 4 * 4 + 0.5 * 1.0 (travel time).
    s = m.summary()
    assert s["cost"] == pytest.approx(25.0 + 8.0 - 1.5 + 16.0 + 0.5)
    terms = {"jerk": 25.0, "yaw": 8.0, "fov": -1.5, "final": 16.0, "time": 0.5}
    for term, val in terms.items():
        assert s[f"cost_{term}"] == pytest.approx(val)
    assert m.summary()["jerk_integral"] == pytest.approx(5.0)


# --- cost -----------------------------------------------------------------------------------------


def test_total_cost_terms_by_hand():
    weights = CostWeights(jerk=2.0, yaw=3.0, fov=5.0, final=7.0, time=11.0)
    terms = total_cost(
        weights,
        dt=[0.1, 0.1, 0.2],
        jerk=[[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 3.0]],
        yaw_acc=[1.0, -2.0, 0.5],
        fov_integrand=[-1.0, 0.5, 2.0],
        final_pos=[1.0, 2.0, 3.0],
        goal=[1.0, 0.0, -1.0],
        duration=4.0,
    )
    expected = {
        "jerk": 2.0 * (0.1 * 1 + 0.1 * 4 + 0.2 * 9),
        "yaw": 3.0 * (0.1 * 1 + 0.1 * 4 + 0.2 * 0.25),
        "fov": 5.0 * (-0.1 + 0.05 + 0.4),
        "final": 7.0 * 20.0,
        "time": 11.0 * 4.0,
    }
    for key, val in expected.items():
        assert terms[key] == pytest.approx(val)
    assert terms["total"] == pytest.approx(192.0)


def test_cos_off_axis_by_hand():
    rot = np.eye(3)[None]
    points = np.array([[[3.0, 0.0, 0.0], [-2.0, 0.0, 0.0], [0.0, 4.0, 0.0], [1.0, 1.0, 0.0]]])
    got = cos_off_axis(rot, np.zeros((1, 3)), points)
    np.testing.assert_allclose(got, [[1.0, -1.0, 0.0, math.sqrt(0.5)]], atol=1e-12)


def test_fov_integrand_sign_and_sum_over_obstacles():
    half = math.cos(math.radians(38.0))
    on_axis = fov_rate([[1.0]], 76.0)
    behind = fov_rate([[-1.0]], 76.0)
    assert on_axis[0] == pytest.approx((half - 1.0) ** 3) and on_axis[0] < 0
    assert behind[0] == pytest.approx((half + 1.0) ** 3) and behind[0] > 0
    both = fov_rate([[1.0, -1.0, 0.0]], 76.0)
    assert both[0] == pytest.approx((half - 1) ** 3 + (half + 1) ** 3 + half**3)
    masked = fov_rate([[1.0, -1.0, 0.0]], 76.0, mask=[[True, False, False]])
    assert masked[0] == pytest.approx((half - 1.0) ** 3)


@pytest.mark.parametrize("field", ["jerk", "yaw", "fov", "final", "time"])
def test_cost_weights_validation(field):
    with pytest.raises(ValueError, match=field):
        CostWeights(**{field: -1.0})


def _elliptic_cos(rel: np.ndarray, stretch: float) -> np.ndarray:
    """The experts' angle with the stretch, camera at the origin along x with z up."""
    return rel[..., 0] / np.sqrt((rel * rel).sum(-1) + stretch * rel[..., 2] ** 2)


def test_fov_stretch_gives_an_elliptic_cone_inside_the_frustum():
    camera = Camera(76.0, 47.0, depth=100.0)
    s = fov_stretch(76.0, 47.0)
    assert fov_stretch(76.0, None) == 0.0 and s > 0.0
    cos_half = math.cos(math.radians(38.0))
    rng = np.random.default_rng(0)
    rel = rng.normal(size=(20000, 3)) + np.array([1.0, 0.0, 0.0])
    counted = _elliptic_cos(rel, s) >= cos_half
    seen = camera.in_fov(np.eye(3), np.zeros(3), rel)[0]
    assert counted.sum() > 1000 and np.all(seen[counted])  # counted as in view => in the frustum
    # It reaches the frustum's edge on both axes: half-angle 38 deg sideways, 23.5 deg up.
    for angle, axis in ((37.9, 1), (38.1, 1), (23.4, 2), (23.6, 2)):
        d = np.zeros(3)
        d[0], d[axis] = 1.0, math.tan(math.radians(angle))
        inside = angle < (38.0 if axis == 1 else 23.5)
        assert (_elliptic_cos(d, s) >= cos_half) == inside, (angle, axis)
        assert bool(camera.in_fov(np.eye(3), np.zeros(3), d[None])[0, 0]) == inside
    # On the axis it scores as the circular cone does; above the frustum the circular cone
    # still counts the point as in view.
    assert _elliptic_cos(np.array([2.0, 0.0, 0.0]), s) == pytest.approx(1.0)
    above = np.array([1.0, 0.0, math.tan(math.radians(30.0))])
    assert _elliptic_cos(above, 0.0) > cos_half > _elliptic_cos(above, s)
