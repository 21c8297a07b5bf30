"""One single-trefoil episode, step by step: where the drone and the obstacle are, how old the
track is, how far its prediction is off, and how much room the pick keeps.

    python docs/results/checks/s27/trace.py SEED CHECKPOINT|shipped [CLEARANCE [COMPANION]]

One line per 0.1 s step: the drone's and the obstacle's true centres, ``gap`` (per axis, the
distance between the centres minus the 0.35 m at which the boxes touch: a collision needs all
three below 0), the track's age, the prediction's error now, and at each decision whether the
pick is feasible as scored and its penetration of the obstacle's box grown by 0.1 / 0.2 / 0.3 m
(``prediction_margin``; 0 means that much room is kept over the whole plan).
"""

import dataclasses
import sys

import numpy as np

sys.path.insert(0, "docs/results/checks/s24")
from watch import env_kwargs

import primer_env
from experts.selection import _default_config, evaluate, select_checked
from primer_il.evaluate import build_planner

GROWN = (0.1, 0.2, 0.3)

seed, checkpoint = int(sys.argv[1]), sys.argv[2]
clearance = float(sys.argv[3]) if len(sys.argv) > 3 else 0.0
companions = sys.argv[4:5]
planner = build_planner(
    "primer",
    checkpoint=None if checkpoint == "shipped" else checkpoint,
    clearance=clearance,
    companions=companions,
)
base = _default_config()
picks: dict[str, tuple[bool, list[float]]] = {}


def choose(obs, candidates):
    pick = select_checked(obs, candidates, planner.selection_config, planner.repairs)
    room = [
        float(evaluate(obs, pick.action[None], dataclasses.replace(base, prediction_margin=m)).collision[0])
        for m in GROWN
    ]
    picks["last"] = (pick.feasible, room)
    return pick.action if pick.feasible or not planner.keep_when_infeasible else None


planner.choose = choose
env = primer_env.parallel_env(**env_kwargs("single"))
obs, infos = env.reset(seed=seed)
planner.warm_up(obs)
picks.clear()
sw = env.unwrapped.swarm
while env.agents:
    t = sw.t
    act = planner.actions(env, obs, infos)
    true_o = sw.obstacles.position(np.array([t]))[0][0]
    ids, pred = sw.perception.predict(0, t, [t], sw.loc_error[0])
    error = np.linalg.norm(pred[0, 0] - true_o) if len(ids) else np.nan
    gap = np.abs(sw.true_pos[0] - true_o) - 0.35
    pick = picks.pop("last", None)
    decided = "" if pick is None else f" feasible={pick[0]} grown={np.round(pick[1], 3).tolist()}"
    print(
        f"t={t:5.2f} drone={np.round(sw.true_pos[0], 2)} obstacle={np.round(true_o, 2)} "
        f"gap={np.round(gap, 2)} "
        f"age={sw.perception.age(t)[0, 0]:4.2f} error={error:4.2f} new_plan={int('drone_0' in act)}{decided}"
    )
    obs, _, _, _, infos = env.step(act)
m = env.metrics()
print({k: m[k] for k in ("success", "collisions_drone_obstacle", "collisions_stale_track", "travel_time")})
