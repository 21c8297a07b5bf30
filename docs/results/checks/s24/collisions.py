"""What each collision of a flight looks like from the drone that collided.

    python docs/results/checks/s24/collisions.py CELL SEED [SEED ...] [--checkpoint PATH] [--ellipse]

Flies the student (the shipped policy by default) in watch.py's env CELL and, at the first
drone-obstacle collision of each seed, prints for that drone and obstacle over the 1.5 s before:
the track's age, how far the drone's prediction of the obstacle's centre was from the truth
(its own frame's offset removed), the drone's clearance from the obstacle's box (negative: an
overlap; both boxes' half edges removed, as the collision test does), the plan status and
whether its decision kept the committed plan because no candidate was feasible.
"""

import argparse

import numpy as np
from watch import env_kwargs

import primer_env
from experts.config import ExpertConfig
from primer_env.core.deconfliction import PlanStatus
from primer_il.evaluate import build_planner

parser = argparse.ArgumentParser()
parser.add_argument("cell")
parser.add_argument("seeds", type=int, nargs="+")
parser.add_argument("--checkpoint")
parser.add_argument("--ellipse", action="store_true")
args = parser.parse_args()
planner = build_planner("primer", checkpoint=args.checkpoint, companions=[], clearance=0.0)
if args.ellipse:
    planner.selection_config = ExpertConfig(fov_y_deg=47.0)
env = primer_env.parallel_env(**env_kwargs(args.cell))
for seed in args.seeds:
    obs, infos = env.reset(seed=seed)
    sw = env.unwrapped.swarm
    rows = []  # per step: t, per (drone, obstacle): age, pred error, clearance; statuses, kept
    hit = None
    while env.agents and hit is None:
        due = [a for a in env.agents if infos[a]["decision_due"]]
        acts = planner.actions(env, obs, infos)
        kept = {a for a in due if a not in acts}
        t = sw.t
        truth = sw.obstacles.position(np.array([t]))[0]  # (m, 3)
        known, pred = sw.perception.predict_all(t, np.full((sw.n, 1), t), np.zeros((sw.n, 3)))
        err = np.where(known, np.linalg.norm(pred[:, :, 0] - truth[None], axis=-1), np.inf)
        gap = np.abs(sw.true_pos[:, None] - truth[None]) - sw._reach[None, sw.n :]
        clearance = np.where((gap > 0).any(-1), np.linalg.norm(np.maximum(gap, 0), axis=-1), gap.max(-1))
        rows.append((t, sw.perception.age(t), err, clearance, sw.last_status.copy(), kept))
        obs, _, _, _, infos = env.step(acts)
        for i, a in enumerate(sorted(infos, key=lambda s: int(s.split("_")[1]))):
            if infos[a]["collision"]:
                gaps = np.abs(sw.true_pos[i][None] - sw.obstacles.position(np.array([sw.t]))[0])
                o = int(np.argmin((gaps - sw._reach[sw.n :]).max(-1)))
                hit = (i, o, sw.t)
                break
    if hit is None:
        print(f"seed {seed}: no drone-obstacle collision")
        continue
    i, o, t_hit = hit
    print(f"seed {seed}: drone {i} hit obstacle {o} at t = {t_hit:.1f} s")
    print("   t     age  pred.err  clearance  status        kept")
    for t, age, err, clr, status, kept in rows[-15:]:
        print(f"  {t:4.1f} {age[i, o]:6.2f} {err[i, o]:8.2f} {clr[i, o]:10.2f}  "
              f"{PlanStatus(int(status[i])).name:12s}  {'yes' if f'drone_{i}' in kept else ''}")  # fmt: skip
