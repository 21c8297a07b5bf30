"""The selection's compiled scoring with and without the slots' reach boxes, on the same calls.

    git show e70554a:experts/scoring.py > /tmp/scoring_before.py
    OMP_NUM_THREADS=1 taskset -c 0 python docs/training/2026-12-19/scoring_prune.py

Records every ``score_candidates`` call of the student's selection on 40 decision states of
exchanges of 1-32 drones (the first states of ``scale``'s episodes), then times both versions in
turn on each recorded call and checks that they return the same arrays, bit for bit.
"""

import sys
import time

import numpy as np
import torch

import experts.selection as selection
from primer_il.benchmark.suites import env_kwargs
from primer_il.checkpoint import load_policy
from primer_il.evaluation import decision_states
from primer_il.planner import StudentPlanner

sys.path.insert(0, "/tmp")
import scoring_before

torch.set_num_threads(1)
planner = StudentPlanner(load_policy())
new = selection.score_candidates
for drones, obstacles in [(1, 2), (3, 2), (8, 8), (16, 4), (32, 2), (32, 16)]:
    fields = {"scenario": "position_exchange", "deconfliction": True, "max_time": 6.0}
    kw = env_kwargs(fields, num_drones=drones, num_obstacles=obstacles, radius=max(3.0, 0.25 * drones))
    states = decision_states(kw, 40, 3_000_000_000, planner)
    calls: list[tuple] = []

    def recording(*args, calls=calls):
        calls.append(args)
        return new(*args)

    selection.score_candidates = recording
    for obs in states:
        planner.choose(obs, planner.propose([obs])[0])
    selection.score_candidates = new
    scoring_before.score_candidates(*calls[0])  # compile
    before, after, same = [], [], True
    for args in calls:
        t0 = time.perf_counter()
        a = scoring_before.score_candidates(*args)
        t1 = time.perf_counter()
        b = new(*args)
        t2 = time.perf_counter()
        before.append(t1 - t0)
        after.append(t2 - t1)
        same &= all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    per_replan = len(calls) / len(states)
    print(
        f"{drones:2d} drones, {obstacles:2d} obstacles: {per_replan:.1f} calls per replan, median per call "
        f"{1e3 * np.median(before):.3f} -> {1e3 * np.median(after):.3f} ms, identical: {same}"
    )
