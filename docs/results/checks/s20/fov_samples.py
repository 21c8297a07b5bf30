"""PARM*'s FOV quadrature: 15 Simpson samples (the config) against 29 (DESIGN: ~28).

For decision states of PRIMER's flights (the envs of paper_single and of paper_multi's 3 + 2
cell), solve PARM* with each setting and compare, for the best label: the solve time, the NLP's
FOV term against a dense (40,001-sample) integral of the same trajectory, and the label's cost
with the dense FOV term.
"""

import sys

import numpy as np

from experts.config import ExpertConfig
from experts.expert import Expert
from experts.scene import scene_from_observation
from primer_env.core.bspline import BSpline
from primer_env.core.camera import attitude_from_flat
from primer_env.core.cost import cos_off_axis, fov_rate
from primer_env.core.trajectory import POS_DEGREE, POS_SCALE, YAW_SCALE, Trajectory, duration_from_action
from primer_env.observation import HORIZON
from primer_il.benchmark.__main__ import compose_config
from primer_il.benchmark.config import settings
from primer_il.benchmark.suites import env_kwargs
from primer_il.evaluate import build_planner
from primer_il.evaluation import decision_states

student = build_planner("primer")
states = []
single = settings(compose_config(["suite=paper_single"]))
multi = settings(compose_config(["suite=paper_multi"]))
exchange = {k: v for k, v in multi.cells[-1].items() if k != "label"}  # 3 agents + 2 obstacles
for kw in (env_kwargs(single.env), env_kwargs(multi.env, **exchange)):
    states += decision_states(kw, 15, 3_000_000_000, student)


def dense_fov(obs, action, cfg):
    sc = scene_from_observation(obs)
    if not len(sc.obstacle_ctrl):
        return 0.0
    traj = Trajectory.from_action(action, sc.start, 0.0)
    t = np.linspace(0, traj.duration * (1 - 1e-12), 40001)
    s = traj.sample(t)
    cen = np.stack([BSpline(c, POS_DEGREE, HORIZON)(t) for c in sc.obstacle_ctrl], axis=1)
    rate = fov_rate(cos_off_axis(attitude_from_flat(s.a, s.yaw), s.p, cen), cfg.fov_x_deg)
    return cfg.weights.fov * float(np.trapezoid(rate, t))


experts = {m: Expert(ExpertConfig(variant="parm_star", fov_samples=m)) for m in (15, 29)}
for e in experts.values():
    e.solve(states[0])
rows = {m: [] for m in experts}
for obs in states:
    for m, e in experts.items():
        lab = e.solve(obs)
        if not lab.ok:
            rows[m].append((lab.solve_time, np.nan, np.nan, np.nan, np.nan))
            continue
        a = lab.actions[0]
        sc = scene_from_observation(obs)
        nlp = e.nlp(*sc.shape)
        ctrl, half, speed = e.slot_data(sc)
        p = nlp.pack_params(sc.start.v, sc.start.a, sc.start.yaw_rate, sc.goal, ctrl, half, speed)
        T = duration_from_action(a[21])
        x = np.concatenate([a[:15] * POS_SCALE, a[15:21] * YAW_SCALE, [T], np.zeros(nlp.num_x - 22)])
        fov_nlp = e.cfg.weights.fov * float(nlp.cost_terms(x, p)[4])
        dense = dense_fov(obs, a, e.cfg)
        rows[m].append((lab.solve_time, lab.costs[0], fov_nlp, dense, lab.costs[0] - fov_nlp + dense))
    print(len(rows[15]), flush=True, file=sys.stderr)
for m, r in rows.items():
    r = np.array(r)
    ok = np.isfinite(r[:, 1])
    print(
        f"fov_samples {m}: solved {ok.sum()}/{len(r)}; solve time median {1e3 * np.median(r[:, 0]):.0f} ms, "
        f"mean {1e3 * np.mean(r[:, 0]):.0f} ms"
    )
    err = r[ok, 2] - r[ok, 3]
    print(
        f"  NLP FOV term minus dense: median {np.median(err):+.3f}, mean {err.mean():+.3f}, "
        f"worst {err.min():+.3f} (dense FOV mean {r[ok, 3].mean():.3f}); "
        f"cost with dense FOV mean {r[ok, 4].mean():.3f}"
    )
both = np.isfinite(np.array(rows[15])[:, 4]) & np.isfinite(np.array(rows[29])[:, 4])
d = np.array(rows[29])[both, 4] - np.array(rows[15])[both, 4]
print(
    f"29 minus 15, cost with the dense FOV, on {both.sum()} states both solved: "
    f"{d.mean():+.3f} +- {d.std(ddof=1) / np.sqrt(len(d)):.3f}"
)
