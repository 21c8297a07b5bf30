"""A/B flights of the shipped student: one line of success, travel, cost and failed seeds.

    python docs/results/checks/s19/exchange_ab.py CELL FIRST LAST [options]

CELL is ``1`` or ``3`` (drones in ``paper_multi``'s exchange: measured latency, deconfliction on)
or ``single`` (``paper_single``'s trefoil). Options change one thing at a time:

    --margin M             the selection's margin (every box; default the ExpertConfig's 0.15)
    --prediction-margin M  the selection's prediction_margin (obstacles only; default 0)
    --env JSON             env fields, e.g. '{"perception": "oracle"}' or '{"share_period": 0.1}'
    --escape               offer 12 moves away from the box the start is inside of, if it is
    --growth C CAP         obstacles' boxes grown by min(C t^2, CAP) at the time t into the plan
                           (needs growth_prototype.diff applied to experts/; not in the package)
"""

import argparse
import json

import numpy as np

import experts.selection as sel
from experts.config import ExpertConfig
from experts.scene import inflated_half_sizes
from primer_env.core.trajectory import POS_SCALE, action_from_duration
from primer_il.checkpoint import load_policy
from primer_il.evaluation import fly
from primer_il.planner import StudentPlanner

parser = argparse.ArgumentParser()
parser.add_argument("cell")
parser.add_argument("first", type=int)
parser.add_argument("last", type=int)
parser.add_argument("--margin", type=float)
parser.add_argument("--prediction-margin", type=float, default=0.0)
parser.add_argument("--env", default="{}")
parser.add_argument("--escape", action="store_true")
parser.add_argument("--growth", type=float, nargs=2)
args = parser.parse_args()

if args.growth:
    import experts.scoring as scoring

    scoring.GROWTH[:] = (*args.growth, 0)  # the prototype's switch


def escapes(scene, cfg, actions):
    """Moves of 0.6-1.2 m straight away from the box the start is inside, 45 deg either side of
    that and vertically, each in 1-1.6 s, with the first candidate's yaw."""
    centres = np.concatenate([scene.obstacle_ctrl[:, 0], scene.agent_ctrl[:, 0]])
    inside = np.all(np.abs(centres) < inflated_half_sizes(scene, cfg), axis=1)
    c = centres[np.argmax(inside)]
    away = -c / max(np.linalg.norm(c), 1e-6)
    dirs = []
    for ang in (0.0, np.pi / 4, -np.pi / 4):
        ca, sa = np.cos(ang), np.sin(ang)
        d = np.array([ca * away[0] - sa * away[1], sa * away[0] + ca * away[1], away[2]])
        dirs.append(d / np.linalg.norm(d))
    dirs.append(np.array([0, 0, 1.0]) if away[2] >= 0 else np.array([0, 0, -1.0]))
    out = []
    for d in dirs:
        for r, duration in ((0.6, 1.0), (1.2, 1.6), (1.2, 1.0)):
            a = np.zeros(22)
            a[:15] = np.tile(d * r / POS_SCALE, 5)
            a[15:21] = actions[0, 15:21]
            a[21] = action_from_duration(duration)
            out.append(a)
    return np.array(out)


if args.escape:
    plain_pick = sel._pick

    def pick(scene, actions, cfg, repairs):
        if sel._slots_inside(scene, cfg).any():
            actions = np.concatenate([actions, escapes(scene, cfg, actions)])
        return plain_pick(scene, actions, cfg, repairs)

    sel._pick = pick

if args.cell == "single":
    kw = dict(scenario="single_trefoil", max_time=30.0, compute_latency=0.15)
else:
    kw = dict(scenario="position_exchange", num_drones=int(args.cell), num_obstacles=2, radius=3.0,
              obstacle_size=0.5, v_max=2.0, a_max=10.0, j_max=30.0, latency_mode="measured",
              deconfliction=True, max_time=30.0)  # fmt: skip
kw.update(json.loads(args.env))
settings = {"prediction_margin": args.prediction_margin}
if args.margin is not None:
    settings["margin"] = args.margin
planner = StudentPlanner(load_policy(None), ExpertConfig(**settings))
res = fly(planner, kw, range(args.first, args.last))
ok = [r for r in res if r["success"] == 1]
bad = [int(r["seed"]) for r in res if r["success"] < 1]
print(
    f"{vars(args)}: {len(ok)}/{len(res)} travel {np.mean([r['travel_time'] for r in ok]):.2f} "
    f"cost {np.mean([r['cost'] for r in ok]):.2f} failed {bad}",
    flush=True,
)
