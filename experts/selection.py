"""Score candidate trajectories on one observation and pick the best: the shared selection function.

Every planner that proposes several trajectories (the student's candidates, or any list of
actions) picks one here. Each candidate is scored on samples in frame f (the sample loop is
compiled in :mod:`experts.scoring`) by what the expert optimizes, plus :data:`PENALTY` times its
collision depth with the predicted, inflated boxes (proven between samples too) and its relative
excess over the limits (held on norms, as the expert's NLP holds them). The pick is the lowest
score among the collision-free candidates; :func:`select_checked` also says whether it is
feasible, so that a planner can keep its committed plan instead. :class:`Repairs` lists the
repairs offered for a learned planner's candidates (smoothing, snapping to the goal, retiming,
shrinking, a local search, clearance). Formulas and the reason for each repair:
docs/design.md#the-selection.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from experts.config import MAX_DOWN_ACC, ExpertConfig
from experts.refinement import Refinement, refine
from experts.scene import (
    Scene,
    inflated_half_sizes,
    scene_from_observation,
    within_planning_radius,
    without_slots,
)
from experts.scoring import score_candidates
from experts.smoothing import smoothed
from primer_env.core.bspline import BSpline, segment_matrices
from primer_env.core.camera import GRAVITY
from primer_env.core.cost import fov_stretch
from primer_env.core.trajectory import (
    NUM_POS_CTRL,
    NUM_SEG,
    NUM_YAW_CTRL,
    POS_DEGREE,
    POS_SCALE,
    T_MAX,
    T_MIN,
    YAW_DEGREE,
    YAW_SCALE,
    action_from_duration,
    duration_from_action,
    start_inverse,
)
from primer_env.observation import HORIZON

FloatArray = NDArray[np.float64]
Mask = NDArray[np.bool_]
#: Weight of one metre of penetration (or one unit of relative limit excess) against the cost.
PENALTY = 1e4
#: Samples per candidate over its duration (odd: Simpson's rule).
NUM_SAMPLES = 25


@dataclass(frozen=True)
class Scores:
    """Per-candidate evaluation, arrays of shape ``(k,)``; ``best`` is the chosen index."""

    cost: FloatArray
    collision: FloatArray
    violation: FloatArray
    score: FloatArray
    best: int
    # max over samples of r_v, sqrt(r_a), cbrt(r_j), |yaw rate|/max, where r_x is the larger of the
    # horizontal norm and the vertical component of x over its limit
    peak_ratio: FloatArray


@functools.cache
def _basis_tables() -> tuple[FloatArray, FloatArray]:
    """Basis values of every derivative at the normalized sample times (duration-1 splines).

    Position ``(4, NUM_SAMPLES, 10)`` (derivative orders 0..3), yaw ``(3, NUM_SAMPLES, 9)``.
    Derivatives of a duration-T trajectory are these divided by ``T ** order``.
    """
    u = np.linspace(0.0, 1.0, NUM_SAMPLES)
    pos = np.stack([_unit_basis(POS_DEGREE, NUM_POS_CTRL, u, nu) for nu in range(4)])
    yaw = np.stack([_unit_basis(YAW_DEGREE, NUM_YAW_CTRL, u, nu) for nu in range(3)])
    for arr in (pos, yaw):
        arr.setflags(write=False)
    return pos, yaw


def _unit_basis(degree: int, n: int, u: FloatArray, nu: int) -> FloatArray:
    unit = np.eye(n)
    return np.stack([BSpline(unit[i], degree, 1.0)(u, nu) for i in range(n)], axis=1)


@functools.cache
def _simpson_weights() -> FloatArray:
    w = np.ones(NUM_SAMPLES)
    w[1:-1:2], w[2:-1:2] = 4.0, 2.0
    w /= 3.0 * (NUM_SAMPLES - 1)  # times the duration gives dt-weighted quadrature
    w.setflags(write=False)
    return w


def _checked(actions: ArrayLike) -> FloatArray:
    actions = np.asarray(actions, dtype=float)
    if actions.ndim != 2 or actions.shape[1] != 22 or len(actions) == 0:
        raise ValueError(f"actions must have shape (k >= 1, 22), got {actions.shape}")
    if not np.all(np.isfinite(actions)) or np.any(np.abs(actions) > 1.0 + 1e-6):
        raise ValueError("actions must be finite and within [-1, 1]")
    return actions


def evaluate(obs: dict, actions: ArrayLike, config: ExpertConfig | None = None) -> Scores:
    """Score ``actions`` ``(k, 22)`` proposed for observation ``obs``; see the module docstring."""
    cfg = config or _default_config()
    actions = _checked(actions)
    return _ranked(_measure(_scene(obs, cfg), actions, cfg))


def _scene(obs: dict, cfg: ExpertConfig) -> Scene:
    """The observation's scene with the goal the expert plans to (clipped to its planning radius)."""
    return within_planning_radius(scene_from_observation(obs), cfg.planning_radius)


class _Measured(NamedTuple):
    """Per-candidate arrays ``(k,)`` from the compiled loop (see :class:`Scores`)."""

    cost: FloatArray
    collision: FloatArray
    violation: FloatArray
    peak_ratio: FloatArray


def _measure(scene: Scene, actions: FloatArray, cfg: ExpertConfig, between: bool = True) -> _Measured:
    """``cost, collision, violation, peak_ratio`` of each action (the compiled loop does the work);
    ``between=False`` tests collisions at the samples only (see :func:`_verified_best`)."""
    bp, by = _basis_tables()
    lim, w = cfg.limits, cfg.weights
    st = scene.start
    return _Measured(
        *score_candidates(
            actions,
            np.concatenate([st.v, st.a, [st.yaw_rate]]),
            scene.goal,
            np.concatenate([scene.obstacle_ctrl, scene.agent_ctrl]),
            inflated_half_sizes(scene, cfg),  # the expert's boxes
            len(scene.obstacle_ctrl),
            bp,
            by,
            _simpson_weights(),
            segment_matrices(POS_DEGREE, NUM_SEG),
            HORIZON,
            start_inverse(POS_DEGREE, 2),
            start_inverse(YAW_DEGREE, 1),
            _LAYOUT,
            np.array([lim.v, lim.a, lim.j, lim.yaw_rate, MAX_DOWN_ACC], dtype=float),
            np.array([w.yaw, w.final, w.time, w.fov, w.jerk], dtype=float),
            float(np.cos(np.deg2rad(cfg.fov_x_deg) / 2.0)),
            fov_stretch(cfg.fov_x_deg, cfg.fov_cone_y),
            GRAVITY,
            between,
        )
    )


def _score(m: _Measured) -> FloatArray:
    """The ranking score of each measured candidate (see the module docstring)."""
    return m.cost + PENALTY * (m.collision + m.violation)


def _ranked(m: _Measured) -> Scores:
    score = _score(m)
    free_of_collision = m.collision <= 0.0
    pool = np.where(free_of_collision, score, np.inf) if free_of_collision.any() else score
    return Scores(m.cost, m.collision, m.violation, score, int(np.argmin(pool)), m.peak_ratio)


_LAYOUT = np.array([T_MIN, T_MAX, POS_SCALE, YAW_SCALE])


@functools.cache
def _default_config() -> ExpertConfig:
    return ExpertConfig()


#: Margin on the stretch factor (the start state is held, so the scaling is not exact).
STRETCH_MARGIN = 1.05
#: How much of the end point's miss each free position control point q3..q7 is moved by in
#: :func:`snapped_to_goal`: a linear ramp, so the start state (q0..q2) is untouched and the path
#: bends gradually toward the goal (moving only the last points, or all of them equally, flew worse).
SNAP_RAMP = np.arange(1, 6) / 5.0


def retimed(actions: FloatArray, factor: FloatArray, shrink: bool = False) -> FloatArray:
    """``actions`` with their total time multiplied by ``factor`` (kept within [T_MIN, T_MAX]);
    with ``shrink``, where that would exceed T_MAX, the free position points (frame f, the start
    at the origin) are scaled by the part of ``factor`` that T_MAX cannot take."""
    out = np.array(actions, dtype=float)
    wanted = duration_from_action(out[:, 21]) * factor
    if shrink:
        out[:, :15] *= np.minimum(T_MAX / wanted, 1.0)[:, None]
    out[:, 21] = action_from_duration(np.clip(wanted, T_MIN, T_MAX))
    return out


def snapped_to_goal(scene: Scene, actions: FloatArray) -> FloatArray:
    """``actions`` with their end point moved onto ``scene.goal`` (frame f): control point q_{2+i}
    moves by ``SNAP_RAMP[i - 1]`` times the miss, i = 1..5 (the results are clipped to [-1, 1])."""
    out = np.array(actions, dtype=float)
    free = out[:, :15].reshape(-1, 5, 3) * POS_SCALE
    miss = scene.goal[None] - free[:, -1]
    free += SNAP_RAMP[None, :, None] * miss[:, None, :]
    out[:, :15] = np.clip(free.reshape(-1, 15) / POS_SCALE, -1.0, 1.0)
    return out


class Choice(NamedTuple):
    """What :func:`select_checked` picked: the action ``(22,)`` and whether, as scored, it is free
    of collision with the predicted obstacles and drones and within the v, a, j and yaw-rate limits
    (``False`` when no candidate, slowed down or not, is). A collision that no candidate can avoid,
    with a box the start is already inside, does not make the pick infeasible; a collision with
    any other box does. (The box the start is inside is excused for the whole candidate, so a
    pick that leaves it and comes back later is not told apart.)"""

    action: FloatArray
    feasible: bool


@dataclass(frozen=True)
class Repairs:
    """The optional repairs of a learned planner's candidates (docs/design.md#the-selection).

    Args:
        smoothing: weight of the jerk-regularized replacement of the free position points
            (:mod:`experts.smoothing`; ``0``: off).
        retime: also offer each candidate with its total time multiplied by its peak ratio to the
            limits (sped up below them, slowed down above; first order, so checked again).
        snap_to_goal: move the end points onto the goal along a ramp (:func:`snapped_to_goal`);
            the originals are ranked when the best snapped candidate is infeasible.
        shrink: fly a copy that would need more than T_MAX in T_MAX, its points drawn to the start.
        refine: the local search around the pick (:mod:`experts.refinement`; ``None``: off).
        clearance: m by which the obstacle boxes are grown for a first pick, flown if feasible.

    The default is none of them, which is what an expert's solutions need."""

    smoothing: float = 0.0
    retime: bool = False
    snap_to_goal: bool = False
    shrink: bool = False
    refine: Refinement | None = None
    clearance: float = 0.0

    def __post_init__(self) -> None:
        for name in ("smoothing", "clearance"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be a finite number >= 0, got {value}")
        if self.refine is not None and not isinstance(self.refine, Refinement):
            raise ValueError(f"refine must be a Refinement or None, got {self.refine!r}")


def select(
    obs: dict, actions: ArrayLike, config: ExpertConfig | None = None, repairs: Repairs = Repairs()
) -> FloatArray:
    """The trajectory to fly: the best of ``actions`` and of their slowed-down (or ``repairs``'
    repaired) versions, as an action (22,), feasible or not; :func:`select_checked` also says
    which. A candidate over a limit is also offered with its total time stretched by the factor
    that brings its peaks within the limits (times :data:`STRETCH_MARGIN`), so that a near-miss in
    timing costs a slower trajectory instead of the choice of a worse path.
    """
    return select_checked(obs, actions, config, repairs).action


def select_checked(
    obs: dict, actions: ArrayLike, config: ExpertConfig | None = None, repairs: Repairs = Repairs()
) -> Choice:
    """:func:`select`, with the chosen candidate's feasibility (see :class:`Choice`)."""
    cfg = config or _default_config()
    actions = _checked(actions)
    if repairs.smoothing:
        actions = smoothed(obs, actions, repairs.smoothing, cfg.limits.j)
    scene = _scene(obs, cfg)
    # The slots excused from the feasibility test, as every candidate starts in their boxes: the
    # ordinary boxes', in the clearance pass too. A start inside a grown box but outside the
    # ordinary one excuses nothing there: no candidate has the room, and excusing the box would
    # pass a pick that runs into the ordinary one as feasible.
    inside = _slots_inside(scene, cfg)
    if repairs.clearance:
        roomy = dataclasses.replace(cfg, prediction_margin=cfg.prediction_margin + repairs.clearance)
        pick = _pick_snapped(scene, actions, roomy, repairs, inside)
        if pick.feasible:
            return pick
    return _pick_snapped(scene, actions, cfg, repairs, inside)


def _pick_snapped(scene: Scene, actions: FloatArray, cfg: ExpertConfig, rep: Repairs, inside: Mask) -> Choice:
    """The pick among the snapped candidates if one is feasible, else among the originals."""
    if rep.snap_to_goal:
        pick = _pick(scene, snapped_to_goal(scene, actions), cfg, rep, inside)
        if pick.feasible:
            return pick
    return _pick(scene, actions, cfg, rep, inside)


def _pick(scene: Scene, actions: FloatArray, cfg: ExpertConfig, repairs: Repairs, inside: Mask) -> Choice:
    """The best of ``actions`` and of their retimed (or slowed-down) copies, and its feasibility,
    the slots ``inside`` (``(k + n,)``) excused from the test."""
    measured = _measure(scene, actions, cfg, between=False)
    if repairs.retime:
        copies = retimed(actions, measured.peak_ratio, repairs.shrink)
    else:
        slow = measured.violation > 0.0
        factor = np.maximum(measured.peak_ratio[slow] * STRETCH_MARGIN, 1.0)
        copies = retimed(actions[slow], factor, repairs.shrink)
    if len(copies):  # score the copies too, then rank all together
        extra = _measure(scene, copies, cfg, between=False)
        actions = np.concatenate([actions, copies])
        measured = _Measured(*(np.concatenate(pair) for pair in zip(measured, extra, strict=True)))
    best, measured = _verified_best(scene, actions, measured, cfg)
    if measured.violation[best] > 0.0:
        best, measured = _within_limits_best(scene, actions, measured, cfg, best)
    collides = measured.collision[best] > 0.0
    if collides and inside.any():  # only then does the start's position matter (most picks are clear)
        # Every candidate is charged for the boxes the start is inside; the pick is still
        # infeasible if it also runs into another one.
        others = without_slots(scene, ~inside)
        collides = _measure(others, actions[best : best + 1], cfg).collision[0] > 0.0
    choice = Choice(actions[best], bool(not collides and measured.violation[best] <= 0.0))
    return _refined(scene, choice, cfg, repairs.refine) if repairs.refine is not None else choice


def _refined(scene: Scene, choice: Choice, cfg: ExpertConfig, settings: Refinement) -> Choice:
    """``choice`` replaced by the local search's result if that passes the whole test (with the
    obstacles' boxes grown by ``settings.clearance``)."""
    if settings.clearance:
        cfg = dataclasses.replace(cfg, prediction_margin=cfg.prediction_margin + settings.clearance)

    def trial(actions: FloatArray) -> tuple[FloatArray, NDArray[np.bool_]]:
        m = _measure(scene, actions, cfg, between=False)
        return _score(m), (m.collision <= 0.0) & (m.violation <= 0.0)

    found = refine(choice.action, choice.feasible, trial, settings)
    if found is None:
        return choice
    full = _measure(scene, found[None], cfg)
    return Choice(found, True) if full.collision[0] <= 0.0 and full.violation[0] <= 0.0 else choice


def _verified_best(
    scene: Scene, actions: FloatArray, sampled: _Measured, cfg: ExpertConfig
) -> tuple[int, _Measured]:
    """The candidate that ranking with the whole collision test would pick (:func:`_ranked`), and
    the measurements it was picked on, from ``sampled``, measured at the samples only.

    The test between samples costs more than the rest of the scoring, and only the pick needs it:
    the best-scored candidate clear at its samples is tested first, and is the pick if it passes.
    If not, every candidate clear at its samples is tested in one call, and the best that passes
    is the pick (ties: the lower index, as ``argmin``). Only when none passes is every candidate
    tested, as the least-colliding pick needs every depth. The pick is the same as with every
    candidate tested.
    """
    ranked = _ranked(sampled)  # its best is the best-scored candidate clear at its samples, if any
    score, clear_at_samples = ranked.score, sampled.collision <= 0.0
    if clear_at_samples.any():
        collision = sampled.collision.copy()
        first = ranked.best
        collision[first] = _measure(scene, actions[first : first + 1], cfg).collision[0]
        if collision[first] <= 0.0:
            return first, sampled._replace(collision=collision)
        rest = np.flatnonzero(clear_at_samples)
        rest = rest[rest != first]
        if len(rest):
            collision[rest] = _measure(scene, actions[rest], cfg).collision
        free = clear_at_samples & (collision <= 0.0)
        if free.any():
            return int(np.argmin(np.where(free, score, np.inf))), sampled._replace(collision=collision)
    full = _measure(scene, actions, cfg)
    return _ranked(full).best, full


def _within_limits_best(
    scene: Scene, actions: FloatArray, measured: _Measured, cfg: ExpertConfig, best: int
) -> tuple[int, _Measured]:
    """The best-scored feasible candidate (clear of collision, between samples too, and within
    every limit) in place of ``best``, which is over a limit, if there is one: a cheap pick over a
    limit would otherwise win on its penalized score and then be refused as infeasible, and the
    drone would keep its committed plan although it was offered a feasible one."""
    within = np.flatnonzero((measured.violation <= 0.0) & (measured.collision <= 0.0))
    if not len(within):
        return best, measured
    collision = measured.collision.copy()
    collision[within] = _measure(scene, actions[within], cfg).collision
    free = within[collision[within] <= 0.0]
    if not len(free):
        return best, measured._replace(collision=collision)
    score = _score(measured)
    return int(free[np.argmin(score[free])]), measured._replace(collision=collision)


def _slots_inside(scene: Scene, cfg: ExpertConfig) -> NDArray[np.bool_]:
    """``(k + n,)``: the slots whose inflated box the start (the origin of frame f) is already
    inside. Every candidate collides with those at its first sample, and the least-penetrating
    one is the way out."""
    centres = np.concatenate([scene.obstacle_ctrl[:, 0], scene.agent_ctrl[:, 0]])  # at t = 0
    return np.all(np.abs(centres) < inflated_half_sizes(scene, cfg), axis=1)
