"""Exploratory: the shipped planner, offered also a family of straight flights that stop on the goal.

    python docs/results/checks/s26/stops.py CELL FIRST LAST OUT.json [NEAR]

Besides the network's candidates, the selection gets straight flights to the goal (in frame f,
as the observation clips it) built from their velocity control points: V0, V1 are fixed by the
start state, V7 = V8 = 0 by the stop, and V2..V6 = alpha_i W along one direction W, chosen so that
the plan ends on the goal. The shapes alpha (``SHAPES``) run from cruising to the end (the
farthest reach, ``reach.py``) to ramps that spread the braking over more segments, as the
time-optimal stop does near the goal (``brake.txt``: from 2 m/s, 1 m short of the goal, the
best plan of this encoding takes 0.77 s, the evenly spaced one 1.57 s). Each shape is offered at
three durations, around the one at which W is at the velocity limit; the yaw points are the
network's first candidate's. The selection scores them like any candidate (retimed, tested for
collisions and limits). With NEAR (m) they are offered only when the goal is closer than that.
CELL and the output as in ``docs/results/checks/s24/student_ab.py``.
"""

import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "s24"))
from watch import env_kwargs, fly_watched, summary  # s24's flights and envs

from experts.scene import scene_from_observation
from primer_env.core.trajectory import (
    NUM_SEG,
    POS_SCALE,
    T_MAX,
    T_MIN,
    action_from_duration,
    start_ctrl,
)
from primer_il.evaluate import build_planner

SHAPES = np.array(
    [
        [1.0, 1.0, 1.0, 1.0, 1.0],
        [1.0, 1.0, 1.0, 1.0, 0.5],
        [1.0, 1.0, 1.0, 0.67, 0.33],
        [1.0, 1.0, 0.86, 0.54, 0.18],
        [1.0, 0.8, 0.6, 0.4, 0.2],
    ]
)
FACTORS = (1.0, 1.15, 1.35)
V_MAX = 2.0


def stops(obs: dict, yaw_from: np.ndarray) -> np.ndarray:
    """``(len(SHAPES) * len(FACTORS), 22)`` straight stops on the goal."""
    scene = scene_from_observation(obs)
    goal, out = scene.goal, []
    for alpha in SHAPES:
        # The duration at which |W| = V_MAX if the start's own reach (V0 / 3 + 2 V1 / 3) is small.
        base = 7.0 * np.linalg.norm(goal) / (V_MAX * (alpha.sum() + 1.0))
        for f in FACTORS:
            duration = float(np.clip(base * f, T_MIN, T_MAX))
            h = duration / NUM_SEG
            q, _ = start_ctrl(scene.start, duration)
            w = (goal - q[2]) / (h * alpha.sum())
            free = q[2] + h * np.cumsum(alpha)[:, None] * w
            act = yaw_from.copy()
            act[:15] = np.clip(free.reshape(-1) / POS_SCALE, -1.0, 1.0)
            act[21] = action_from_duration(duration)
            out.append(act)
    return np.array(out)


class _Stops:
    def __init__(self, planner, near: float) -> None:
        self.planner, self.near = planner, near
        self.count = len(SHAPES) * len(FACTORS)
        planner.propose = self.propose  # actions() and warm_up() call it through the instance

    def propose(self, observations: list[dict]) -> np.ndarray:
        cands = self.planner.network(observations)
        extra = []
        for o, c in zip(observations, cands, strict=True):
            if np.linalg.norm(scene_from_observation(o).goal) < self.near:
                extra.append(stops(o, c[0]))
            else:  # copies of the first candidate: the same pick as without
                extra.append(np.repeat(c[:1], self.count, axis=0))
        return np.concatenate([cands, np.stack(extra)], axis=1)


if __name__ == "__main__":
    cell, first, last, out = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
    near = float(sys.argv[5]) if len(sys.argv) > 5 else np.inf
    planner = build_planner("primer", companions=[], clearance=0.0)
    _Stops(planner, near)
    res = fly_watched(planner, env_kwargs(cell), range(first, last))
    with open(out, "w") as f:
        json.dump(res, f)
    print(summary(f"{cell} {first}..{last - 1} shipped + stops (near {near})", res), flush=True)
