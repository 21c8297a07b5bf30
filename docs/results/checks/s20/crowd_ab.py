"""Crowded exchanges with the shipped student: a start inside one box excuses only that box
(the current selection) or every collision of the pick (``old``, as before s20)."""

import sys

import numpy as np

import experts.scene as scene_mod
import experts.selection as sel
from primer_il.benchmark.__main__ import compose_config
from primer_il.benchmark.config import settings
from primer_il.benchmark.suites import _radius, env_kwargs
from primer_il.evaluate import build_planner
from primer_il.evaluation import fly

variant, first, count = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
if variant == "old":

    def no_slots(scene, keep):  # scored against no box at all: every collision excused
        return scene_mod.without_slots(scene, np.zeros_like(keep))

    sel.without_slots = no_slots
s = settings(compose_config(["suite=scale"]))
planner = build_planner("primer", 6)
total = 0
for n, m in ((8, 2), (8, 4), (8, 8), (8, 16), (16, 2), (16, 4)):
    kw = env_kwargs(s.env, num_drones=n, num_obstacles=m, radius=_radius(s, n))
    res = fly(planner, kw, range(first, first + count))
    wins = sum(r["success"] for r in res)
    total += wins
    print(f"{variant} {n} drones {m} obstacles: {wins:.0f}/{count}", flush=True)
print(f"{variant} total {total:.0f}/{6 * count}")
