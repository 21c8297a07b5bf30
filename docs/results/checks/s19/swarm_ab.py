# ruff: noqa: E501  (a diagnostic script: imports follow the patch they need; long report lines)
import sys

import numpy as np
import torch

import primer_env
from primer_il.evaluate import build_planner

torch.set_num_threads(1)
n = int(sys.argv[1])
planner = build_planner("primer")
env = primer_env.parallel_env(
    scenario="position_exchange",
    num_drones=n,
    num_obstacles=2,
    radius=max(3.0, 0.25 * n),
    max_time=8.0,
    compute_latency=0.15,
)
obs, infos = env.reset(seed=3_000_000_000)
planner.warm_up(obs)
times = []
times_t = []
while env.agents:
    due = [a for a in env.agents if infos[a]["decision_due"]]
    actions = planner.actions(env, obs, infos)
    times += [planner.last_compute_time[a] for a in due]
    times_t += [env.unwrapped.swarm.t] * len(due)
    obs, _, _, _, infos = env.step(actions)
decon = env.unwrapped.swarm.decon
check = sum(d.check_seconds for d in decon) / max(1, sum(d.submitted for d in decon))
m = env.unwrapped.swarm.metrics if False else None
mt = env.unwrapped.metrics()
early = np.array(times)[np.array(times_t) < 3.3]
print(
    f"t_end {env.unwrapped.swarm.t:.1f} dd {mt['collisions_drone_drone']} do {mt['collisions_drone_obstacle']} first 3.3 s: {1e3 * np.median(early):.3f} ms ({len(early)}) ",
    end="",
)
print(
    f"{n} drones: per-drone {1e3 * np.median(times):.3f} ms check {1e3 * check:.3f} ms ({len(times)} plans)",
    flush=True,
)
