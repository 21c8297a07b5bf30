# ruff: noqa: E501, B007  (a diagnostic script: imports follow the patch they need; long report lines)
import pickle
import time

import numpy as np
import torch

from primer_il.evaluate import build_planner

torch.set_num_threads(1)
states = pickle.load(open("/tmp/s19/states8.pkl", "rb"))
planner = build_planner("primer")
for o, c in states[:5]:
    planner.choose(o, c)
sel, net = [], []
for o, c in states:
    t0 = time.perf_counter()
    planner.choose(o, c)
    sel.append(time.perf_counter() - t0)
for o, c in states[::4]:
    t0 = time.perf_counter()
    planner.propose([o])
    net.append(time.perf_counter() - t0)
print(
    f"selection median {1e3 * np.median(sel):.3f} mean {1e3 * np.mean(sel):.3f} ms; network (1 obs) {1e3 * np.median(net):.3f} ms; {len(states)} states"
)
