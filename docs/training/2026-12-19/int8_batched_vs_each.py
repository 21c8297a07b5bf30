"""int8 with the mirror: several observations through torch's batched forward, against the
compiled forward one observation at a time, per drone, for 1-32 observations at once.

    OMP_NUM_THREADS=1 taskset -c 0 python docs/training/2026-12-19/int8_batched_vs_each.py

Both are timed in turn on each group of recorded observations, so a change of load reaches them
alike: ``InferencePolicy.batched`` (torch's forward, what flew several due drones until
2026-12-19) and calling the policy (the compiled forward, each observation on its own).
"""

import time

import numpy as np
import torch

from primer_il.bench import recorded_observations
from primer_il.checkpoint import load_policy
from primer_il.inference import InferencePolicy

torch.set_num_threads(1)
net = InferencePolicy(load_policy(None), "int8", mirror=True)
observations = recorded_observations(640)
with torch.inference_mode():
    for n in (1, 3, 8, 32):
        groups = [observations[i : i + n] for i in range(0, len(observations) - n + 1, n)][:100]
        batched, each = [], []
        for group in groups[:3]:  # warm-up
            net.batched(group)
            net(group)
        for group in groups:
            t0 = time.perf_counter()
            net.batched(group)
            t1 = time.perf_counter()
            net(group)
            t2 = time.perf_counter()
            batched.append((t1 - t0) / n)
            each.append((t2 - t1) / n)
        print(
            f"{n:2d} at once, per drone: batched torch {1e3 * np.median(batched):.3f} ms, "
            f"compiled each {1e3 * np.median(each):.3f} ms ({len(groups)} groups)"
        )
