"""The smoothing repair lowers jerk, keeps the encoding's fixed parts, and can be switched off."""

import numpy as np
import pytest

import primer_env
from experts.selection import Repairs, evaluate, select
from experts.smoothing import smoothed
from primer_env.core.trajectory import ACC_SCALE, POS_SCALE, VEL_SCALE, FlatState, Trajectory


def _obs_and_noisy_candidates(seed: int = 0, k: int = 6):
    env = primer_env.parallel_env(scenario="single_trefoil")
    obs, _ = env.reset(seed=seed)
    o = obs["drone_0"]
    rng = np.random.default_rng(seed)
    actions = np.zeros((k, 22))
    actions[:, :15] = np.linspace(0.02, 0.1, 5).repeat(3)[None] + 0.01 * rng.standard_normal((k, 15))
    actions[:, 21] = -0.75  # short: about 1 s, where point noise becomes large jerk
    return o, np.clip(actions, -1, 1)


def _state(o: dict) -> FlatState:
    """The start state in frame f (origin at the drone, zero yaw), as the observation gives it."""
    return FlatState(np.zeros(3), o["own"][0:3] * VEL_SCALE, o["own"][3:6] * ACC_SCALE, 0.0, 0.0)


def _max_jerk(o: dict, action: np.ndarray) -> float:
    traj = Trajectory.from_action(action, _state(o), 0.0)
    return float(np.abs(traj.sample(np.linspace(0, traj.duration, 400)).j).max())


def test_weight_zero_changes_nothing():
    o, actions = _obs_and_noisy_candidates()
    np.testing.assert_array_equal(smoothed(o, actions, 0.0, 30.0), actions)


def test_smoothing_lowers_the_jerk_and_keeps_yaw_and_time():
    o, actions = _obs_and_noisy_candidates()
    out = smoothed(o, actions, 30.0, 30.0)
    np.testing.assert_array_equal(out[:, 15:], actions[:, 15:])  # yaw points and total time
    before = [_max_jerk(o, a) for a in actions]
    after = [_max_jerk(o, a) for a in out]
    assert all(b > 30.0 for b in before)  # the noisy candidates violate the jerk limit
    assert all(a < 0.5 * b for a, b in zip(after, before, strict=True)), (before, after)
    heavier = [_max_jerk(o, a) for a in smoothed(o, actions, 300.0, 30.0)]
    assert all(h <= a + 1e-9 for h, a in zip(heavier, after, strict=True))  # more weight, less jerk


def test_the_smoothed_points_minimize_the_stated_objective():
    """Perturbing the solution in any direction does not lower the objective it claims to minimize."""
    from experts.smoothing import SIGMA

    o, actions = _obs_and_noisy_candidates(k=1)
    weight, j_max = 30.0, 30.0
    state = _state(o)

    def objective(action: np.ndarray) -> float:
        traj = Trajectory.from_action(action, state, 0.0)
        jerk = traj.sample(np.linspace(0.0, traj.duration, 25)).j
        moved = (action[:15] - actions[0, :15]) * POS_SCALE
        return float(np.sum(moved**2) / SIGMA**2 + weight * np.mean(np.sum(jerk**2, axis=1)) / j_max**2)

    best = smoothed(o, actions, weight, j_max)[0]
    rng = np.random.default_rng(1)
    for _ in range(20):
        probe = best.copy()
        probe[:15] += 1e-4 * rng.standard_normal(15)
        assert objective(probe) >= objective(best) - 1e-9


def test_select_with_smoothing_picks_a_feasible_candidate():
    o, actions = _obs_and_noisy_candidates()
    chosen = select(o, actions, repairs=Repairs(smoothing=30.0))
    assert evaluate(o, chosen[None]).violation[0] == pytest.approx(0.0, abs=1e-9)


def test_bad_weight():
    o, actions = _obs_and_noisy_candidates()
    with pytest.raises(ValueError, match="weight"):
        smoothed(o, actions, -1.0, 30.0)
