"""The selection's pick with three collision tests, on the same states and candidates, interleaved in
one process: the samples only (before 2026-12-20), between samples one tried candidate at a time
(fa2a1c7), and the first tried candidate then the rest in one call (the current code)."""

import time

import numpy as np

from experts import selection as S
from primer_il.evaluate import build_planner
from primer_il.evaluation import decision_states

batch = S._verified_best


def samples_only(scene, actions, sampled, cfg):
    return S._ranked(sampled).best, sampled


def one_at_a_time(scene, actions, sampled, cfg):  # fa2a1c7
    score = sampled.cost + S.PENALTY * (sampled.collision + sampled.violation)
    clear = sampled.collision <= 0.0
    collision = sampled.collision.copy()
    for i in np.argsort(np.where(clear, score, np.inf), kind="stable"):
        if not clear[i]:
            break
        collision[i] = S._measure(scene, actions[i : i + 1], cfg).collision[0]
        if collision[i] <= 0.0:
            return int(i), sampled._replace(collision=collision)
    full = S._measure(scene, actions, cfg)
    return S._ranked(full).best, full


def every_candidate(scene, actions, sampled, cfg):
    full = S._measure(scene, actions, cfg)
    return S._ranked(full).best, full


variants = {
    "samples only": samples_only,
    "every candidate": every_candidate,
    "one at a time": one_at_a_time,
    "batch (current)": batch,
}
pl = build_planner("primer")
scenes = {
    "single trefoil": dict(scenario="single_trefoil", max_time=30.0, compute_latency=0.15),
    "3 + 2": dict(scenario="position_exchange", num_drones=3, num_obstacles=2, radius=3.0, obstacle_size=0.5),
    "8 + 4": dict(scenario="position_exchange", num_drones=8, num_obstacles=4, radius=3.0),
    "32 + 16": dict(scenario="position_exchange", num_drones=32, num_obstacles=16, radius=8.0),
}
for label, kw in scenes.items():
    items = [(o, pl.propose([o])[0]) for o in decision_states(kw, 120, seed=3_000_000_000, planner=pl)]
    t = {k: [] for k in variants}
    picks = {k: [] for k in variants}
    for o, c in items:
        for k, f in variants.items():
            S._verified_best = f
            t0 = time.perf_counter()
            ch = S.select_checked(o, c, pl.selection_config, pl.repairs)
            t[k].append(time.perf_counter() - t0)
            picks[k].append((ch.action.tobytes(), ch.feasible))
    S._verified_best = batch
    ref = picks["every candidate"]
    same = {k: sum(a == b for a, b in zip(v, ref, strict=True)) for k, v in picks.items()}
    print(
        f"{label}: {len(items)} states; median ms "
        + ", ".join(f"{k} {1e3 * np.median(v):.3f}" for k, v in t.items())
        + "; p90 ms "
        + ", ".join(f"{1e3 * np.percentile(v, 90):.3f}" for v in t.values())
        + "; picks as every candidate: "
        + ", ".join(f"{same[k]}" for k in variants)
    )
