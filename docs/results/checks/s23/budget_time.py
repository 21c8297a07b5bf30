"""The selection's time with the local search at 8, 16 and 32 trials per round (0: off).

    python docs/results/checks/s23/budget_time.py

For swarms of 1, 3, 8 and 32 drones among 2 obstacles (a position exchange of seed 1, flown 3 s
by the shipped planner), times ``choose`` (the selection and its repairs; not the network) on up
to 8 drones' observations, 5 times each, and prints the medians in ms.
"""

import dataclasses
import time

import numpy as np

import primer_env
from experts.refinement import Refinement
from primer_il.evaluate import build_planner

for n in (1, 3, 8, 32):
    env = primer_env.parallel_env(
        scenario="position_exchange", num_drones=n, num_obstacles=2, radius=max(3.0, 0.25 * n)
    )
    obs, infos = env.reset(seed=1)
    base = build_planner("primer", refine=False)
    for _ in range(30):
        obs, _, _, _, infos = env.step(base.actions(env, obs, infos))
    states = list(obs.values())[:8]
    candidates = base.propose(states)
    out = []
    for samples in (0, 8, 16, 32):
        planner = build_planner("primer", refine=samples > 0)
        if samples:
            planner.repairs = dataclasses.replace(planner.repairs, refine=Refinement(samples=samples))
        for o, c in zip(states, candidates, strict=True):
            planner.choose(o, c)  # compile and warm up
        times = []
        for _ in range(5):
            for o, c in zip(states, candidates, strict=True):
                t0 = time.perf_counter()
                planner.choose(o, c)
                times.append(time.perf_counter() - t0)
        out.append(f"{samples}: {np.median(times) * 1e3:.2f}")
    print(f"{n} drones, selection median ms by samples per round:", ", ".join(out), flush=True)
