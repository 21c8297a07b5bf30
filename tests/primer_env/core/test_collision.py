"""The conflict test is conservative: it never misses an overlap that dense sampling finds."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from primer_env.core.collision import conflict, obstacle_boxes, plan_boxes, trajectory_boxes
from primer_env.core.obstacles import TrefoilObstacles
from primer_env.core.trajectory import FlatState, Plan, Trajectory

MARGIN = 0.3


def _random_trajectory(rng: np.random.Generator, t0: float, spread: float) -> Trajectory:
    state = FlatState(
        rng.uniform(-1, 1, 3),
        rng.uniform(-2, 2, 3),
        rng.uniform(-3, 3, 3),
        rng.uniform(-np.pi, np.pi),
        rng.uniform(-1, 1),
    )
    action = rng.uniform(-1, 1, 22)
    action[:15] *= spread
    return Trajectory.from_action(action, state, t0)


def _dense_overlap(a: Plan, b: Plan, margin: float, t_from: float, t_to: float) -> bool:
    t = np.linspace(t_from, t_to, 4000)
    gap = np.abs(a.sample(t).p - b.sample(t).p)
    return bool(np.any(np.all(gap < margin, axis=1)))


@settings(max_examples=150, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    spread=st.sampled_from([0.02, 0.05, 0.1]),
    shift=st.floats(0.0, 3.0),
)
def test_plan_conflict_never_misses_sampled_overlap(seed: int, spread: float, shift: float) -> None:
    rng = np.random.default_rng(seed)
    a = Plan.single(_random_trajectory(rng, 0.0, spread))
    # b: a two-piece plan (a switch in the middle), starting later by `shift`.
    first = _random_trajectory(rng, shift, spread)
    t_switch = shift + 0.5 * first.duration
    b = Plan.single(first).then(
        Trajectory.from_action(rng.uniform(-spread, spread, 22), first.state_at(t_switch), t_switch),
        t_switch,
        keep_after=0.0,
    )
    # A plan is defined from its first switch time on; compare where both are.
    if _dense_overlap(a, b, MARGIN, shift, 15.0):
        assert conflict(plan_boxes(a), plan_boxes(b), MARGIN)


def test_conflict_is_not_vacuous() -> None:
    """Far-apart hovers do not conflict; coincident ones do; time windows matter."""
    here = Plan.single(Trajectory.hover([0, 0, 1], 0.0))
    far = Plan.single(Trajectory.hover([5, 0, 1], 0.0))
    assert not conflict(plan_boxes(here), plan_boxes(far), MARGIN)
    assert conflict(plan_boxes(here), plan_boxes(Plan.single(Trajectory.hover([0.2, 0, 1], 0.0))), MARGIN)
    # Same place but disjoint time windows: no conflict.
    boxes = trajectory_boxes(Trajectory.hover([0, 0, 1], 0.0)).clip(0.0, 1.0)
    later = trajectory_boxes(Trajectory.hover([0, 0, 1], 2.0)).clip(2.0, 3.0)
    assert not conflict(boxes, later, MARGIN)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31 - 1))
def test_trajectory_vs_trefoil_box(seed: int) -> None:
    rng = np.random.default_rng(seed)
    obstacles = TrefoilObstacles(
        center=rng.uniform(-1, 1, (1, 3)),
        scale=rng.uniform(0.5, 2.0, (1, 3)),
        offset=rng.uniform(0, 2 * np.pi, 1),
        slower=rng.uniform(0.5, 3.0, 1),
        size=np.full((1, 3), 0.5),
    )
    traj = _random_trajectory(rng, 0.0, 0.08)
    margin = (0.2 + 0.5) / 2
    t = np.linspace(0.0, 8.0, 8000)
    gap = np.abs(traj.sample(t).p - obstacles.position(t)[:, 0])
    boxes = obstacle_boxes(obstacles, 0, 0.0, 8.0, dt=0.2)
    if np.any(np.all(gap < margin, axis=1)):
        assert conflict(trajectory_boxes(traj).clip(0.0, 8.0), boxes, margin)
    # The obstacle's swept boxes contain its sampled centre.
    idx = np.minimum((t / 0.2).astype(int), len(boxes) - 1)
    centre = obstacles.position(t)[:, 0]
    assert np.all(centre >= boxes.lo[idx] - 1e-9) and np.all(centre <= boxes.hi[idx] + 1e-9)
