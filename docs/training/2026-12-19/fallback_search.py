"""Experiment (not shipped): when none of the student's candidates is feasible, search offsets.

Run as ``python docs/training/2026-12-19/fallback_search.py <primer_il.evaluate overrides>``.
It patches :func:`experts.selection._pick`: when the pick is not feasible (every candidate collides
with a predicted box or exceeds a limit, so the planner would keep its committed plan), the four
best-ranked candidates are offered again with their free position points moved by an offset that
grows along the trajectory (20 % of it at q3, all of it at q7), in 26 directions and 3 lengths
(0.5, 1 and 2 m; ``FB_RADII``), and the best feasible one is flown. The counts of picks, infeasible
picks and rescued picks are printed at exit.

Measured 2026-12-19 on 300 3 + 2 exchanges (seeds 7,000..): 290 / 300 against the shipped
planner's 295 / 300; 318 of 538 infeasible picks were rescued.
"""

import atexit
import os
import sys

import numpy as np

import experts.selection as selection
from primer_env.core.trajectory import POS_SCALE

RADII = [float(r) for r in os.environ.get("FB_RADII", "0.5,1.0,2.0").split(",")]
TOP = 4
RAMP = np.array([0.2, 0.45, 0.7, 0.9, 1.0])  # share of the offset at q3..q7
_steps = (-1, 0, 1)
_cube = np.array([(x, y, z) for x in _steps for y in _steps for z in _steps if x or y or z], float)
DIRECTIONS = _cube / np.linalg.norm(_cube, axis=1, keepdims=True)
OFFSETS = np.concatenate([r * DIRECTIONS for r in RADII])  # (78, 3), metres
STATS = {"picks": 0, "infeasible": 0, "rescued": 0}
_original_pick = selection._pick


def _pick_with_search(scene, actions, cfg, repairs):
    choice = _original_pick(scene, actions, cfg, repairs)
    STATS["picks"] += 1
    if choice.feasible:
        return choice
    STATS["infeasible"] += 1
    ranked = np.argsort(selection._ranked(selection._measure(scene, actions, cfg)).score)[:TOP]
    shift = (OFFSETS[:, None, :] * RAMP[:, None]).reshape(len(OFFSETS), 15) / POS_SCALE
    offered = np.repeat(actions[ranked][:, None], len(OFFSETS), axis=1)
    offered[..., :15] += shift[None]
    rescue = _original_pick(scene, np.clip(offered.reshape(-1, actions.shape[1]), -1, 1), cfg, repairs)
    if rescue.feasible:
        STATS["rescued"] += 1
        return rescue
    return choice


if __name__ == "__main__":
    selection._pick = _pick_with_search
    atexit.register(lambda: print("fallback search:", STATS, file=sys.stderr))
    from primer_il.evaluate import main

    main()
