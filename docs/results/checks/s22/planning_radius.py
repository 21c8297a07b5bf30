"""PARM* with another planning radius (the distance to which the goal is clipped; default 10 m).

    python docs/results/checks/s22/planning_radius.py RA CELL FIRST COUNT

CELL is ``1`` (``paper_multi``'s 1 + 2 exchange, with the env's fixed latency so that the flights
do not depend on the machine's load) or ``single`` (``paper_single``'s trefoil). Prints success,
mean travel, cost and its terms over the successful episodes.
"""

import dataclasses
import sys

import numpy as np

from experts.expert import Expert
from experts.planner import ExpertPlanner
from primer_il.evaluate import expert_config
from primer_il.evaluation import fly

ra, cell, first, count = float(sys.argv[1]), sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
planner = ExpertPlanner(Expert(dataclasses.replace(expert_config("parm_star"), planning_radius=ra)))
if cell == "single":
    kw = dict(scenario="single_trefoil", max_time=30.0, compute_latency=0.15)
else:
    kw = dict(scenario="position_exchange", num_drones=int(cell), num_obstacles=2, radius=3.0,
              obstacle_size=0.5, v_max=2.0, a_max=10.0, j_max=30.0, deconfliction=True,
              max_time=30.0, latency_mode="fixed")  # fmt: skip
res = fly(planner, kw, range(first, first + count))
ok = [r for r in res if r["success"]]
names = ("cost_time", "cost_final", "cost_fov", "cost_yaw")
terms = " ".join(f"{t[5:]} {np.mean([r[t] for r in ok]):.2f}" for t in names)
print(
    f"Ra {ra} cell {cell} seeds {first}..{first + count - 1}: {len(ok)}/{len(res)}, travel "
    f"{np.mean([r['travel_time'] for r in ok]):.3f} s, "
    f"cost {np.mean([r['cost'] for r in ok]):.2f} ({terms}), "
    f"FOV rate {np.mean([r['fov_rate'] for r in ok]):.3f}"
)
