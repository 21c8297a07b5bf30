"""A local search around the selection's pick: random perturbations, kept when they score lower.

A learned planner's candidates imitate the expert's solutions, but none of them sits at a local
minimum of the cost the expert optimizes: the student's total time and control points are off by
a little everywhere, and the selection can only choose among them. Scoring one candidate takes
the compiled scorer 5-20 us (more with every occupied observation slot), so tens of trials
around the pick fit in a replanning budget of a few milliseconds. :func:`refine` runs such a
search (by default 8 rounds of 8 trials, which keeps a drone's full step within 5 ms in swarms;
32 per round does not):

- each round draws ``samples`` Gaussian perturbations of the incumbent, one standard deviation
  per coordinate given in metres, radians and seconds (:meth:`Refinement.steps`): the free
  position control points q3..q6, the six free yaw control points and the total time. The end
  point q7 is held (the selection has snapped it onto the goal, unless the snapped candidates
  were all infeasible): letting it move traded the final position for a shorter time (its weight
  is 100 per square metre; tried on 200 seeds);
- the lowest-scored trial replaces the incumbent if it scores lower; a round without a gain
  halves the steps;
- when the pick is feasible, a trial must be too (clear of every box at its samples and within
  every limit), so the search never trades safety for cost. When it is not, any lower score is
  a gain (the way out of a limit excess from rest, for instance).

The caller verifies the result with its full test (between the samples too) and keeps its own
pick when that fails. The search is deterministic: its generator is seeded anew on every call,
so one observation always gives one action.
"""

from __future__ import annotations

import numbers
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from primer_env.core.trajectory import POS_SCALE, T_MAX, T_MIN, YAW_SCALE

FloatArray = NDArray[np.float64]
#: ``trial(actions (n, 22)) -> (score (n,), acceptable (n,))``: the selection's score of each action
#: and whether it is clear of every box and within every limit, at the samples.
Trial = Callable[[FloatArray], tuple[FloatArray, NDArray[np.bool_]]]


@dataclass(frozen=True)
class Refinement:
    """Settings of :func:`refine`: trials per round, rounds, the perturbations' standard
    deviations (position control points in m, yaw control points in rad, total time in s), and
    ``clearance``, an extra inflation of the obstacles' boxes (m) in the search's tests: the
    selection then accepts only a result that keeps that much more room around every predicted
    obstacle than the pick had to (a faster trajectory meets the obstacles elsewhere, and their
    predictions are what is uncertain). A feasible pick without that room is scored with the
    grown boxes' penalty, so a trial that has the room replaces it even at a higher cost."""

    samples: int = 8
    rounds: int = 8
    position_step: float = 0.1
    yaw_step: float = 0.05
    time_step: float = 0.1
    clearance: float = 0.2
    seed: int = 0

    def __post_init__(self) -> None:
        for name, least in (("samples", 1), ("rounds", 1), ("seed", 0)):
            val = getattr(self, name)
            if not isinstance(val, int) or isinstance(val, bool) or val < least:
                raise ValueError(f"refinement {name} must be an integer >= {least}, got {val!r}")
        for name in ("position_step", "yaw_step", "time_step", "clearance"):
            val = getattr(self, name)
            real = isinstance(val, numbers.Real) and not isinstance(val, bool)
            if not (real and np.isfinite(val) and val >= 0.0):
                raise ValueError(f"refinement {name} must be a finite number >= 0, got {val!r}")

    def steps(self) -> FloatArray:
        """``(22,)`` standard deviations in the action's normalized units (the end point's 0)."""
        position = np.full(15, self.position_step / POS_SCALE)
        position[12:] = 0.0  # q7, the end point
        yaw = np.full(6, self.yaw_step / YAW_SCALE)
        time = [self.time_step / ((T_MAX - T_MIN) / 2.0)]  # the action maps [-1, 1] onto [T_MIN, T_MAX]
        return np.concatenate([position, yaw, time])


def refine(
    action: FloatArray, feasible: bool, trial: Trial, settings: Refinement = Refinement()
) -> FloatArray | None:
    """The best action found around ``action`` (22,) (see the module docstring), or ``None`` when
    no trial scored lower than ``action`` itself. ``feasible`` says whether ``action`` is clear and
    within the limits; then only trials that are count."""
    rng = np.random.default_rng(settings.seed)
    steps = settings.steps()
    best = np.asarray(action, dtype=float)[None]
    best_score = float(trial(best)[0][0])
    scale, improved = 1.0, False
    for _ in range(settings.rounds):
        trials = np.clip(best + scale * steps * rng.standard_normal((settings.samples, 22)), -1.0, 1.0)
        score, acceptable = trial(trials)
        if feasible:
            score = np.where(acceptable, score, np.inf)
        i = int(np.argmin(score))
        if score[i] < best_score:
            best, best_score, improved = trials[i : i + 1], float(score[i]), True
        else:
            scale *= 0.5
    return best[0] if improved else None
