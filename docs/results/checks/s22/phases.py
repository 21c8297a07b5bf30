"""Single trefoil (paper_single's env): when the drone first comes within given distances of its goal.

    python docs/results/checks/s22/phases.py PLANNER FIRST LAST ['{"shrink": true}'] [TAG]

PLANNER is ``primer`` or ``parm_star`` (``primer_il.evaluate.build_planner``; the JSON gives its
keyword arguments). Prints success, mean travel and cost over the successful episodes, and the
mean time [s] at which the true distance to the goal first fell to each mark [m] (the drone
starts 8.49 m away); writes the episodes to /tmp/s22/ph_PLANNER_TAG.json (create /tmp/s22 first).
"""

import json
import sys

import numpy as np

import primer_env
from primer_il.evaluate import build_planner

name, first, last = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
extra = json.loads(sys.argv[4]) if len(sys.argv) > 4 else {}
tag = sys.argv[5] if len(sys.argv) > 5 else "x"
planner = build_planner(name, **extra)
env = primer_env.parallel_env(scenario="single_trefoil", max_time=30.0, compute_latency=0.15)
marks = [8.0, 7.5, 7.0, 6.0, 4.0, 2.0, 1.0, 0.75, 0.5]
out, warm = [], False
for seed in range(first, last):
    obs, infos = env.reset(seed=seed)
    if not warm and hasattr(planner, "warm_up"):
        planner.warm_up(obs)
        obs, infos = env.reset(seed=seed)
        warm = True
    sw = env.unwrapped.swarm
    hit: dict[float, float] = {}
    while env.agents:
        obs, _, _, _, infos = env.step(planner.actions(env, obs, infos))
        d = float(np.linalg.norm(sw.true_pos[0] - sw.goals[0]))
        hit.update({m: float(sw.t) for m in marks if m not in hit and d <= m})
    met = {k: float(v) for k, v in env.metrics().items() if isinstance(v, (int, float))}
    out.append({"seed": seed, "hit": hit, **met})
env.close()
json.dump(out, open(f"/tmp/s22/ph_{name}_{tag}.json", "w"))
ok = [o for o in out if o["success"]]
print(
    name,
    extra,
    f"{len(ok)}/{len(out)}",
    f"travel {np.mean([o['travel_time'] for o in ok]):.3f} cost {np.mean([o['cost'] for o in ok]):.2f}",
)
print(" ".join(f"{m}:{np.mean([o['hit'][m] for o in ok if m in o['hit']]):.2f}" for m in marks))
