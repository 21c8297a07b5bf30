# ruff: noqa: E402, E501  (a diagnostic script: imports follow the patch they need; long report lines)
"""Trace a failing exchange: what the colliding drone knew, planned and flew before the hit."""

import sys

import numpy as np

import primer_env
from experts.selection import evaluate
from primer_env.core.trajectory import Trajectory
from primer_il.evaluate import build_planner

seed = int(sys.argv[1])
nd = int(sys.argv[2]) if len(sys.argv) > 2 else 3
kw = dict(
    scenario="position_exchange",
    num_drones=nd,
    num_obstacles=2,
    radius=3.0,
    obstacle_size=0.5,
    v_max=2.0,
    a_max=10.0,
    j_max=30.0,
    latency_mode="measured",
    deconfliction=True,
    max_time=30.0,
)
import os

planner = build_planner("primer", prediction_margin=float(os.environ.get("PM", "0.1")))
env = primer_env.parallel_env(**kw)
obs, infos = env.reset(seed=seed)
planner.warm_up(obs)
obs, infos = env.reset(seed=seed)
sw = env.unwrapped.swarm
hist = []
while env.agents:
    due = [a for a in env.agents if infos[a]["decision_due"]]
    ctxs = {a: sw.contexts[int(a.split("_")[1])] for a in due}
    acts = planner.actions(env, obs, infos)
    subm = {}
    for a, act in acts.items():
        c = ctxs[a]
        j = int(a.split("_")[1])
        tr = Trajectory.from_action(act, c.state, c.t_a)
        ts = c.t_a + np.linspace(0, 6.0, 121)
        p = tr.sample(np.minimum(ts, tr.t_end)).p
        true_o = sw.obstacles.position(ts).transpose(1, 0, 2) + sw.loc_error[j]  # into the estimated frame
        kn, pr = sw.perception.predict_all(sw.t, np.broadcast_to(ts, (sw.n, 121)), sw.loc_error)
        g_true = (np.abs(p[None] - true_o).max(-1) - 0.35).min(-1)
        g_pred = (np.abs(p[None] - pr[j]).max(-1) - 0.35).min(-1)
        sc = evaluate(obs[a], np.asarray(act)[None])
        subm[a] = (c.t_a, tr.t_end - c.t_a, g_true, g_pred, float(sc.collision[0]), float(sc.violation[0]))
    rec = {
        "t": sw.t,
        "due": due,
        "sent": sorted(acts),
        "pos": sw.true_pos.copy(),
        "obst": sw.obstacles.position([sw.t])[0],
        "age": sw.perception.age(sw.t).copy(),
    }
    # what each due drone was told about the obstacles: predicted centres over the next 2 s
    tt = sw.t + np.linspace(0, 2, 21)
    known, pred = sw.perception.predict_all(sw.t, np.broadcast_to(tt, (sw.n, 21)), sw.loc_error)
    truth = sw.obstacles.position(tt).transpose(1, 0, 2)  # (m, 21, 3)
    rec["pred_err"] = np.linalg.norm(pred - truth[None] - sw.loc_error[:, None, None], axis=-1)  # (n, m, 21)
    # the committed plan of every drone over the next 1 s: true and predicted Chebyshev gaps
    tt1 = sw.t + np.linspace(0, 1.0, 11)
    plan = sw._committed_stack().sample(np.broadcast_to(tt1, (sw.n, 11)))[0][
        ..., :3
    ]  # (n, 11, 3) estimated frame
    tru_o = sw.obstacles.position(tt1).transpose(1, 0, 2)
    kn, pr1 = sw.perception.predict_all(sw.t, np.broadcast_to(tt1, (sw.n, 11)), sw.loc_error)
    rec["true_gap"] = (np.abs((plan - sw.loc_error[:, None])[:, None] - tru_o[None]).max(-1) - 0.35).min(
        -1
    )  # (n, m)
    rec["pred_gap"] = (np.abs(plan[:, None] - pr1).max(-1) - 0.35).min(-1)
    rec["goal_d"] = np.linalg.norm(sw.goals - sw.true_pos, axis=1)
    obs, _, term, trunc, infos = env.step(acts)
    rec["status"] = {a: int(infos[a]["plan_status"]) for a in infos}
    rec["coll"] = {a: infos[a]["collision"] for a in infos}
    rec["subm"] = subm
    hist.append(rec)
m = env.unwrapped.metrics() if hasattr(env.unwrapped, "metrics") else None
print(
    "metrics:",
    {k: m[k] for k in ("success", "collisions_drone_obstacle", "collisions_stale_track", "travel_time")},
)
hit = next((k for k, r in enumerate(hist) if any(r["coll"].values())), None)
if hit is None:
    print("no collision")
    sys.exit()
who = [a for a, c in hist[hit]["coll"].items() if c]
print("collision at step", hit, "t", round(hist[hit]["t"], 2), who)
i = int(who[0].split("_")[1])
half = 0.5 / 2 + 0.2 / 2
for r in hist[max(0, hit - 25) : hit + 1]:
    gap = (
        np.abs(r["pos"][i] - r["obst"]).max(axis=1) - half
    )  # Chebyshev gap per obstacle (box overlap when < 0)
    rel = r["obst"] - r["pos"][i]
    print(
        f"t {r['t']:5.2f} due {'Y' if f'drone_{i}' in r['due'] else ' '} sent {'Y' if f'drone_{i}' in r['sent'] else ' '} "
        f"status {r['status'][f'drone_{i}']} gap "
        + " ".join(f"{g:5.2f}" for g in gap)
        + " age "
        + " ".join(f"{a:4.2f}" for a in r["age"][i])
        + " err1s "
        + " ".join(f"{e:4.2f}" for e in r["pred_err"][i][:, :11].max(axis=1))
        + " plan1s true "
        + " ".join(f"{g:5.2f}" for g in r["true_gap"][i])
        + " pred "
        + " ".join(f"{g:5.2f}" for g in r["pred_gap"][i])
        + f" goal {r['goal_d'][i]:.2f}"
        + " rel "
        + " ".join(np.array2string(x, precision=2, suppress_small=True) for x in rel)
    )

if len(sys.argv) > 3:
    ks = [k for k in range(max(0, hit - 15), hit + 1)]
    kinds = []
    for k in ks:
        r = hist[k]
        if who[0] in r["subm"]:
            ta, T, gt, gp, col, vio = r["subm"][who[0]]
            kinds.append("E" if col > 0 else ("P" if gt.min() < 0 else "c"))
        elif f"{who[0]}" in r["due"]:
            kinds.append("k")  # due, nothing sent: kept its plan
        else:
            kinds.append(".")
    sts = "".join(str(hist[k]["status"][who[0]]) for k in ks)
    print(
        f"seed {seed} hit t {hist[hit]['t']:.1f} {who} kinds {''.join(kinds)} status {sts} age {hist[hit]['age'][i].round(2)}"
    )
    sys.exit()
print(
    "submitted plans of",
    who[0],
    "(t_A, T, true gap min per obstacle over the plan + hover to 6 s, predicted gap, scored collision, violation)",
)
for r in hist[max(0, hit - 25) : hit + 1]:
    if who[0] in r["subm"]:
        ta, T, gt, gp, col, vio = r["subm"][who[0]]
        print(
            f"t {r['t']:5.2f} t_A {ta:5.2f} T {T:4.2f} true "
            + " ".join(f"{g:5.2f}" for g in gt)
            + " pred "
            + " ".join(f"{g:5.2f}" for g in gp)
            + f" scored coll {col:.3f} viol {vio:.3f} status-after {r['status'][who[0]]}"
        )
