"""PARM* with the FOV term's circular cone (the default) or the elliptic cone of the frustum.

    python docs/results/checks/s24/fov_ab.py CELL FIRST LAST cone|ellipse OUT.json

CELL as in watch.py, the exchanges with a fixed latency of 0.15 s instead of the measured one, so
that two runs side by side fly the same plans. ``ellipse`` sets the expert's ``fov_y_deg`` to the
camera's 47 deg (experts.config.ExpertConfig). Writes every episode's metrics (and ``blind``) to
OUT.json and prints one line of means (over the successful episodes for travel and cost).
"""

import dataclasses
import json
import sys
import time

from watch import env_kwargs, fly_watched, summary  # this folder (on sys.path as the script's)

from experts.expert import Expert
from experts.planner import ExpertPlanner
from primer_il.evaluate import expert_config

cell, first, last, mode, out = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4], sys.argv[5]
cfg = expert_config("parm_star")
if mode == "ellipse":
    cfg = dataclasses.replace(cfg, fov_y_deg=47.0)
elif mode != "cone":
    raise SystemExit(f"mode must be cone or ellipse, got {mode!r}")
start = time.time()
res = fly_watched(ExpertPlanner(Expert(cfg)), env_kwargs(cell, fixed=True), range(first, last))
with open(out, "w") as f:
    json.dump(res, f)
print(f"{summary(f'{cell} {first}..{last - 1} {mode}', res)} ({time.time() - start:.0f} s)", flush=True)
