"""Tests of ``primer_env.core.perception``: tracks, prediction, sharing, forgetting, oracle mode.

Tracking mode is fed hand-made noiseless detections (static, constant-velocity, jumping), so the
expected predictions are known exactly; oracle predictions are compared with the documented trefoil
formula written out here.
"""

import numpy as np
import pytest

from primer_env.core.obstacles import TrefoilObstacles
from primer_env.core.perception import Perception, PerceptionConfig


def _obstacles(n):
    """``n`` obstacles; their motion matters only in oracle mode."""
    return TrefoilObstacles(
        center=np.array([[1.0, 2.0, 1.5], [-3.0, 0.5, 2.0], [0.0, 0.0, 1.0]])[:n],
        scale=np.array([[2.0, 1.0, 0.5], [1.0, 1.5, 1.0], [1.0, 1.0, 1.0]])[:n],
        offset=np.array([0.3, -1.0, 2.0])[:n],
        slower=np.array([3.0, 2.0, 1.0])[:n],
        size=np.full((n, 3), 0.5),
    )


def _detect(perc, drone, obstacle, times, positions, num_drones, num_obstacles):
    """Feed noiseless detections of one obstacle by one drone."""
    times = np.asarray(times, float)
    seen = np.zeros((len(times), num_drones, num_obstacles), bool)
    seen[:, drone, obstacle] = True
    measured = np.zeros((len(times), num_drones, num_obstacles, 3))
    measured[:, drone, obstacle] = positions
    perc.detect(times, seen, measured)


def _tracking(num_drones=2, num_obstacles=2, **cfg):
    return Perception(num_drones, _obstacles(num_obstacles), PerceptionConfig(**cfg))


# --- oracle ---------------------------------------------------------------------------------------


def test_oracle_returns_exact_positions_with_frame_offset():
    obs = _obstacles(2)
    perc = Perception(3, obs, PerceptionConfig(mode="oracle"))
    assert perc.oracle
    times = np.array([0.0, 1.5, 4.0])
    offset = np.array([0.1, -0.2, 0.05])
    ids, pos = perc.predict(1, 0.0, times, offset)
    np.testing.assert_array_equal(ids, [0, 1])
    assert pos.shape == (2, 3, 3)
    for i in range(2):
        c, s, o, k = obs.center[i], obs.scale[i], obs.offset[i], obs.slower[i]
        tau = times / k
        expected = np.stack(
            [
                s[0] / 6 * (np.sin(tau + o) + 2 * np.sin(2 * tau + o)) + c[0],
                s[1] / 5 * (np.cos(tau + o) - 2 * np.cos(2 * tau + o)) + c[1],
                -s[2] / 2 * np.sin(3 * tau + o) + c[2],
            ],
            axis=1,
        )
        np.testing.assert_allclose(pos[i], expected + offset, atol=1e-12)


def test_oracle_ignores_detections():
    perc = Perception(1, _obstacles(1), PerceptionConfig(mode="oracle"))
    _detect(perc, 0, 0, [0.0], [[100.0, 100.0, 100.0]], 1, 1)
    _, pos = perc.predict(0, 0.0, [0.0], np.zeros(3))
    np.testing.assert_allclose(pos[0, 0], _obstacles(1).position(0.0)[0, 0])


# --- tracking -------------------------------------------------------------------------------------


def test_static_obstacle_is_predicted_exactly():
    perc = _tracking(noise_sigma=0.0)
    centre = np.array([1.0, -2.0, 1.5])
    _detect(perc, 0, 1, np.arange(0.0, 0.55, 0.05), centre, 2, 2)
    ids, pos = perc.predict(0, 0.5, [0.5, 1.0, 2.0, 6.0], np.zeros(3))
    np.testing.assert_array_equal(ids, [1])  # obstacle 0 was never seen
    np.testing.assert_allclose(pos[0], np.tile(centre, (4, 1)), atol=1e-9)


def test_single_detection_gives_constant_prediction():
    perc = _tracking()
    _detect(perc, 0, 0, [0.3], [[1.0, 2.0, 3.0]], 2, 2)
    ids, pos = perc.predict(0, 0.3, [0.3, 0.8], np.zeros(3))
    np.testing.assert_array_equal(ids, [0])
    np.testing.assert_allclose(pos[0], [[1.0, 2.0, 3.0]] * 2, atol=1e-12)


@pytest.mark.parametrize("poly_degree", [1, 2])
def test_constant_velocity_obstacle_extrapolates_then_holds(poly_degree):
    perc = _tracking(poly_degree=poly_degree, extrapolate=1.0, window=1.0, max_samples=20)
    p0, vel = np.array([0.0, 1.0, 2.0]), np.array([0.5, -0.3, 0.1])
    times = np.arange(0.0, 2.0 + 1e-9, 0.05)  # more than max_samples detections
    _detect(perc, 0, 0, times, p0 + times[:, None] * vel, 2, 2)
    t_last = times[-1]
    query = t_last + np.array([0.0, 0.3, 0.9, 1.0, 1.5, 4.0])
    _, pos = perc.predict(0, t_last, query, np.zeros(3))
    held = np.minimum(query, t_last + 1.0)  # extrapolate 1 s, then hold
    np.testing.assert_allclose(pos[0], p0 + held[:, None] * vel, atol=1e-8)


def test_fit_uses_only_the_window():
    perc = _tracking(poly_degree=0, window=0.4)
    first, second = np.array([0.0, 0.0, 1.0]), np.array([3.0, 3.0, 1.0])
    _detect(perc, 0, 0, np.arange(0.0, 1.0, 0.1), first, 2, 2)
    _detect(perc, 0, 0, np.arange(1.5, 2.05, 0.1), second, 2, 2)
    _, pos = perc.predict(0, 2.0, [2.0, 2.5], np.zeros(3))
    np.testing.assert_allclose(pos[0], [second, second], atol=1e-12)


def test_track_keeps_only_the_last_max_samples():
    perc = _tracking(poly_degree=0, window=100.0, max_samples=3)
    times = np.arange(10.0)
    _detect(perc, 0, 0, times, np.stack([times, -times, np.ones(10)], axis=1), 2, 2)
    _, pos = perc.predict(0, 9.0, [9.0], np.zeros(3))
    np.testing.assert_allclose(pos[0, 0], [8.0, -8.0, 1.0], atol=1e-9)  # mean of t = 7, 8, 9


def test_shared_fit_predicts_like_its_owner():
    perc = _tracking(extrapolate=0.5)
    p0, vel = np.array([1.0, 0.0, 2.0]), np.array([-0.2, 0.3, 0.0])
    times = np.arange(0.0, 1.0, 0.1)
    _detect(perc, 0, 0, times, p0 + times[:, None] * vel, 2, 2)
    fit = perc.own_fit(0, 0)  # what a share of drone 0 carries
    (row,) = perc.share([0])
    np.testing.assert_array_equal(perc.share_coeffs[row, 0], fit.coeffs)
    assert perc.share_t[row, 0] == fit.t_last
    query = np.array([0.9, 1.2, 5.0])
    held = np.minimum(query, 0.9 + 0.5)
    np.testing.assert_allclose(fit.position(query), p0 + held[:, None] * vel, atol=1e-8)
    np.testing.assert_allclose(fit.position(query), perc.predict(0, 0.9, query, np.zeros(3))[1][0])


def test_predict_all_matches_per_drone_predict():
    perc = _tracking(num_drones=3, num_obstacles=2)
    _detect(perc, 0, 0, [0.0, 0.1, 0.2], [[1.0, 0.0, 0.0], [1.1, 0.0, 0.0], [1.2, 0.0, 0.0]], 3, 2)
    _detect(perc, 2, 1, [0.1, 0.2], [[0.0, 5.0, 1.0], [0.0, 5.0, 1.0]], 3, 2)
    times = np.array([[0.2, 0.5], [1.0, 2.0], [0.3, 0.4]])  # each drone its own times
    offsets = np.array([[0.1, 0.0, 0.0], [0.0, 0.2, 0.0], [0.0, 0.0, 0.3]])
    known, pos = perc.predict_all(0.2, times, offsets)
    np.testing.assert_array_equal(known, [[True, False], [False, False], [False, True]])
    assert pos.shape == (3, 2, 2, 3)
    for drone in range(3):
        ids, one = perc.predict(drone, 0.2, times[drone], offsets[drone])
        np.testing.assert_array_equal(ids, np.nonzero(known[drone])[0])
        np.testing.assert_allclose(pos[drone, ids], one)
    np.testing.assert_allclose(pos[0, 0], [[1.2, 0.0, 0.0], [1.5, 0.0, 0.0]], atol=1e-9)
    np.testing.assert_array_equal(pos[~known], 0.0)


@pytest.mark.parametrize("times", [[0.0, 0.0], [0.0, 0.1, 0.1]])
def test_repeated_detection_times_still_give_the_position(times):
    perc = _tracking()
    for t in times:  # e.g. the same instant reported twice
        _detect(perc, 0, 0, [t], [[1.0, 2.0, 3.0]], 2, 2)
    _, pos = perc.predict(0, times[-1], [times[-1], times[-1] + 0.2], np.zeros(3))
    np.testing.assert_allclose(pos[0], [[1.0, 2.0, 3.0]] * 2, atol=1e-9)


def test_unseen_obstacles_and_drones_know_nothing():
    perc = _tracking(num_drones=3, num_obstacles=3)
    _detect(perc, 0, 2, [0.0, 0.1], [[1.0, 1.0, 1.0]] * 2, 3, 3)
    ids, pos = perc.predict(0, 0.1, [0.1, 0.2], np.zeros(3))
    np.testing.assert_array_equal(ids, [2])
    assert pos.shape == (1, 2, 3)
    ids, pos = perc.predict(1, 0.1, [0.1, 0.2], np.zeros(3))
    assert ids.shape == (0,) and pos.shape == (0, 2, 3)
    assert perc.own_fit(1, 2) is None


def test_shared_fit_lets_another_drone_know_the_obstacle():
    perc = _tracking(num_drones=3)
    p0, vel = np.array([2.0, 0.0, 1.0]), np.array([0.0, 0.4, 0.0])
    times = np.arange(0.0, 0.55, 0.05)
    _detect(perc, 0, 1, times, p0 + times[:, None] * vel, 3, 2)
    (row,) = perc.share([0])
    np.testing.assert_array_equal(np.isfinite(perc.share_t[row]), [False, True])  # only what it saw
    perc.receive_shares([1], [row])

    query = [0.5, 1.0]
    ids0, pos0 = perc.predict(0, 0.5, query, np.zeros(3))
    ids1, pos1 = perc.predict(1, 0.5, query, np.zeros(3))
    np.testing.assert_array_equal(ids1, [1])
    np.testing.assert_array_equal(ids0, ids1)
    np.testing.assert_allclose(pos1, pos0)
    np.testing.assert_allclose(pos1[0], p0 + np.array(query)[:, None] * vel, atol=1e-8)
    assert perc.predict(2, 0.5, query, np.zeros(3))[0].shape == (0,)  # no share received


def test_most_recent_fit_wins():
    perc = _tracking(num_drones=2, num_obstacles=1, poly_degree=0)
    old, new, newest = [0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [2.0, 0.0, 1.0]
    _detect(perc, 1, 0, [0.0], [old], 2, 1)  # drone 1's own detection at t = 0
    _detect(perc, 0, 0, [1.0], [new], 2, 1)  # drone 0 sees it later
    stale = perc.share([1])
    perc.receive_shares([1], perc.share([0]))
    np.testing.assert_allclose(perc.predict(1, 1.0, [1.0], np.zeros(3))[1][0, 0], new)
    perc.receive_shares([1], stale)  # an older share does not replace a newer one
    np.testing.assert_allclose(perc.predict(1, 1.0, [1.0], np.zeros(3))[1][0, 0], new)
    _detect(perc, 1, 0, [2.0], [newest], 2, 1)  # now drone 1's own track is the newest
    np.testing.assert_allclose(perc.predict(1, 2.0, [2.0], np.zeros(3))[1][0, 0], newest)


def test_of_equally_recent_shares_the_first_to_arrive_is_kept():
    perc = _tracking(num_drones=3, num_obstacles=1, poly_degree=0)
    _detect(perc, 0, 0, [1.0], [[1.0, 0.0, 1.0]], 3, 1)  # the same frame seen from two drones
    _detect(perc, 1, 0, [1.0], [[1.2, 0.0, 1.0]], 3, 1)
    perc.receive_shares([2, 2], perc.share([1, 0]))
    np.testing.assert_allclose(perc.predict(2, 1.0, [1.0], np.zeros(3))[1][0, 0], [1.2, 0.0, 1.0])


def test_obstacle_is_forgotten_after_forget_after():
    perc = _tracking(forget_after=5.0)
    _detect(perc, 0, 0, [0.5, 1.0], [[1.0, 1.0, 1.0]] * 2, 2, 2)
    perc.receive_shares([1], perc.share([0]))
    for drone in (0, 1):
        assert perc.predict(drone, 5.9, [6.0], np.zeros(3))[0].tolist() == [0]
        assert perc.predict(drone, 6.1, [6.1], np.zeros(3))[0].tolist() == []


def test_age_counts_from_the_detection_the_prediction_rests_on():
    perc = _tracking(num_drones=3, num_obstacles=2)
    _detect(perc, 0, 1, [0.2, 0.5], [[1.0, 1.0, 1.0]] * 2, 3, 2)
    _detect(perc, 1, 1, [0.9], [[1.0, 1.0, 1.0]], 3, 2)
    perc.receive_shares([0], perc.share([1]))  # drone 1's newer detection
    perc.receive_shares([2], perc.share([0]))  # drone 0's own fit: it rests on t = 0.5
    age = perc.age(1.5)
    np.testing.assert_allclose(age[:, 1], [0.6, 0.6, 1.0])
    assert np.all(np.isinf(age[:, 0]))  # never detected by anyone
    oracle = Perception(3, _obstacles(2), PerceptionConfig(mode="oracle"))
    np.testing.assert_array_equal(oracle.age(1.5), np.zeros((3, 2)))


def test_ages_at_a_steps_samples_count_only_the_detections_made_by_then():
    perc = _tracking(num_drones=2, num_obstacles=1)
    _detect(perc, 0, 0, [0.2], [[1.0, 1.0, 1.0]], 2, 1)
    _detect(perc, 0, 0, [1.05], [[1.0, 1.0, 1.0]], 2, 1)  # mid-step: the step's samples 1.01..1.10
    samples = np.round(np.arange(1, 11) * 0.01 + 1.0, 2)
    ages = perc.ages_at(samples)
    assert ages.shape == (10, 2, 1)
    np.testing.assert_allclose(ages[:, 0, 0], np.where(samples < 1.05, samples - 0.2, samples - 1.05))
    np.testing.assert_allclose(perc.ages_at([1.1])[0], perc.age(1.1))  # after the last: as age()
    assert np.all(np.isinf(ages[:, 1, 0]))  # drone 1 never heard of it
    oracle = Perception(2, _obstacles(1), PerceptionConfig(mode="oracle"))
    np.testing.assert_array_equal(oracle.ages_at(samples), np.zeros((10, 2, 1)))


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("mode", "perfect"),
        ("noise_sigma", -0.1),
        ("window", 0.0),
        ("max_samples", 0),
        ("poly_degree", 3),
        ("poly_degree", -1),
        ("extrapolate", -0.5),
        ("forget_after", 0.0),
    ],
)
def test_invalid_config_names_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        PerceptionConfig(**{field: value})


def test_detections_of_other_shapes_are_refused_by_name():
    perc = _tracking(num_drones=2, num_obstacles=2)
    with pytest.raises(ValueError, match="seen must be"):
        perc.detect([0.1], np.zeros((1, 3, 2), bool), np.zeros((1, 3, 2, 3)))
    with pytest.raises(ValueError, match="measured must be"):
        perc.detect([0.1], np.zeros((1, 2, 2), bool), np.zeros((1, 2, 2)))
