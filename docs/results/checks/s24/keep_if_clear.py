"""Exploratory: the shipped student keeps its committed plan, when no candidate is feasible, only if
that plan is still clear of the predicted obstacles; otherwise it flies the best candidate.

    python docs/results/checks/s24/keep_if_clear.py CELL FIRST LAST OUT.json [HORIZON]

The committed plan is sampled every 0.1 s over the next HORIZON seconds (default 1.5) and tested
against the drone's own predictions of the obstacles it knows, each box inflated as the
selection inflates it (half the drone, half the obstacle's size, the 0.15 m margin), all in the
drone's estimated frame. The drone's own committed plan is what an onboard planner knows; here
it is read from the env's internals, which a library planner should not do (a real version would
need the observation to carry it). CELL as in watch.py.
"""

import json
import sys
import time

import numpy as np
from watch import env_kwargs, fly_watched, summary

from experts.config import ExpertConfig
from experts.selection import select_checked
from primer_env.core.trajectory import PlanStack
from primer_il.evaluate import build_planner

cell, first, last, out = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
horizon = float(sys.argv[5]) if len(sys.argv) > 5 else 1.5
student = build_planner("primer", companions=[], clearance=0.0)
margin = ExpertConfig().margin
counts = {"infeasible": 0, "flown instead": 0}


def committed_collides(env, i: int) -> bool:
    sw = env.unwrapped.swarm
    plan = sw.decon[i].committed
    if plan is None or not sw.obstacles.num:
        return False
    times = sw.t + np.arange(1, round(horizon / 0.1) + 1) * 0.1
    path = PlanStack([plan]).sample(times[None])[0, 0, :, :3]  # (m, 3), the drone's estimated frame
    ids, centres = sw.perception.predict(i, sw.t, times, sw.loc_error[i])
    if not len(ids):
        return False
    reach = (sw.cfg.drone_size + sw.obstacles.size[ids]) / 2.0 + margin  # (k, 3)
    return bool((np.abs(path[None] - centres) < reach[:, None]).all(-1).any())


class KeepIfClear:
    def warm_up(self, obs):
        student.warm_up(obs)

    def actions(self, env, obs, infos):
        due = [a for a in env.agents if infos[a]["decision_due"]]
        if not due:
            return {}
        started = time.perf_counter()
        candidates = student.propose([obs[a] for a in due])
        share = (time.perf_counter() - started) / len(due)
        acts = {}
        for agent, cand in zip(due, candidates, strict=True):
            t0 = time.perf_counter()
            pick = select_checked(obs[agent], cand, student.selection_config, student.repairs)
            if pick.feasible:
                acts[agent] = pick.action
            else:
                counts["infeasible"] += 1
                if committed_collides(env, int(agent.split("_")[1])):
                    counts["flown instead"] += 1
                    acts[agent] = pick.action
            env.unwrapped.set_compute_time(agent, share + time.perf_counter() - t0)
        return acts


res = fly_watched(KeepIfClear(), env_kwargs(cell), range(first, last))
with open(out, "w") as f:
    json.dump(res, f)
print(summary(f"{cell} {first}..{last - 1} keep-if-clear {horizon} s", res), counts, flush=True)
