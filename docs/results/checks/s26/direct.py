"""Exploratory: the shipped planner, its candidates offered also with a straight path to the goal.

    python docs/results/checks/s26/direct.py CELL FIRST LAST OUT.json

Each of the network's candidates gets a copy whose free position points q3..q7 lie evenly on
the segment from q2 (fixed by the start state and the candidate's duration) to the goal (in
frame f, as the observation clips it), with the candidate's yaw points and duration. Evenly
spaced points give equal velocity control points V2..V6 and the stop in the last two segments:
the farthest one plan reaches within its velocity limit (``reach.py``), the shape of a
time-optimal flight. The selection then treats the copies like any candidate: snapped,
retimed to the limits, scored, tested for collisions and limits. So a drone flies straight at
the limits only when that path is collision-free on its predictions and costs less. CELL and
the output as in ``docs/results/checks/s24/student_ab.py``.
"""

import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "s24"))
from watch import env_kwargs, fly_watched, summary  # s24's flights and envs

from experts.scene import scene_from_observation
from primer_env.core.trajectory import POS_SCALE, duration_from_action, start_ctrl
from primer_il.evaluate import build_planner

FRACTIONS = np.arange(1, 6)[:, None] / 5.0  # q3..q7 at 1/5 .. 5/5 of the way from q2


def straight_copies(obs: dict, candidates: np.ndarray) -> np.ndarray:
    """``candidates`` (K, 22) with q3..q7 on the line from each one's q2 to the goal."""
    scene = scene_from_observation(obs)
    out = candidates.copy()
    for k, cand in enumerate(candidates):
        q_start, _ = start_ctrl(scene.start, float(duration_from_action(cand[21])))
        q2 = q_start[2]
        free = q2 + FRACTIONS * (scene.goal - q2)
        out[k, :15] = np.clip(free.reshape(-1) / POS_SCALE, -1.0, 1.0)
    return out


class _Direct:
    def __init__(self, planner) -> None:
        self.planner = planner
        planner.propose = self.propose  # actions() and warm_up() call it through the instance

    def propose(self, observations: list[dict]) -> np.ndarray:
        cands = self.planner.network(observations)
        extra = np.stack([straight_copies(o, c) for o, c in zip(observations, cands, strict=True)])
        return np.concatenate([cands, extra], axis=1)


if __name__ == "__main__":
    cell, first, last, out = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
    planner = build_planner("primer", companions=[], clearance=0.0)
    _Direct(planner)
    res = fly_watched(planner, env_kwargs(cell), range(first, last))
    with open(out, "w") as f:
        json.dump(res, f)
    print(summary(f"{cell} {first}..{last - 1} shipped + straight copies", res), flush=True)
