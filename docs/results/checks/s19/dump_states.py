import pickle

import torch

import primer_env
from primer_il.evaluate import build_planner

torch.set_num_threads(1)
n = 8
planner = build_planner("primer")
env = primer_env.parallel_env(
    scenario="position_exchange",
    num_drones=n,
    num_obstacles=2,
    radius=3.0,
    max_time=8.0,
    compute_latency=0.15,
)
obs, infos = env.reset(seed=3_000_000_000)
planner.warm_up(obs)
states = []
while env.agents:
    due = [a for a in env.agents if infos[a]["decision_due"]]
    if due:
        cands = planner.propose([obs[a] for a in due])
        states += [(obs[a], c) for a, c in zip(due, cands, strict=False)]
    obs, _, _, _, infos = env.step(planner.actions(env, obs, infos))
pickle.dump(states, open("/tmp/s19/states8.pkl", "wb"))
print(len(states))
