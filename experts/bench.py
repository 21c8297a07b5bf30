"""Expert benchmark: solve time, success and cost of PARM / PARM*, and flights in the environment.

    python -m experts.bench [--scenes 50] [--flights 20] [--out docs/results/experts/README.md]

*Solves*: for each environment (1 agent + 2 obstacles, 3 agents + 2 obstacles, the paper's
position exchange on a 3.0 m circle, oracle prediction) ``--scenes`` seeded scenes are made by
flying the straight-to-goal baseline a random 0-20 steps; drone 0's observation is then labeled by
PARM and PARM* with 1 trajectory, and with 6 both in one process and with two solve processes
(:mod:`experts.solve_pool`). Reported: median and p90 solve time (the whole ``Expert.solve``
call, after warm-up solves that build the NLP of the shape), the optimal rate, and the median cost
of the best trajectory. Every configuration sees the same scenes.

*Flights*: PARM* (1 trajectory) drives the drone(s) with measured compute latency, deconfliction
on and perfect prediction, over ``--flights`` seeds of the single-trefoil scene and the 1 agent + 2
obstacle exchange: success count, FOV rate and travel time.

BLAS threads are pinned to one per process. A benchmark, not a test.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from tqdm import tqdm  # noqa: E402

from experts.config import ExpertConfig  # noqa: E402
from experts.expert import Expert  # noqa: E402
from experts.planner import ExpertPlanner  # noqa: E402
from primer_env import parallel_env  # noqa: E402
from primer_env.baseline import straight_to_goal  # noqa: E402

ENVS = {"1 agent + 2 obst": 1, "3 agents + 2 obst": 3}
#: (name, variant, trajectories, solve processes): 6 trajectories on one core and on two.
PLANNERS = [
    ("PARM", "parm", 1, 1),
    ("PARM", "parm", 6, 1),
    ("PARM", "parm", 6, 2),
    ("PARM*", "parm_star", 1, 1),
    ("PARM*", "parm_star", 6, 1),
    ("PARM*", "parm_star", 6, 2),
]
#: Median solve-time targets (ms) per (variant, trajectories, processes, env); the others have
#: none. One trajectory on one core (how labeling runs, one label per core); six with both cores
#: of a 2-core machine.
TARGET_MS = {
    ("parm", 1, 1, "1 agent + 2 obst"): 40.0,
    ("parm", 1, 1, "3 agents + 2 obst"): 40.0,
    ("parm_star", 1, 1, "1 agent + 2 obst"): 100.0,
    ("parm_star", 1, 1, "3 agents + 2 obst"): 200.0,
    ("parm_star", 6, 2, "1 agent + 2 obst"): 400.0,
    ("parm_star", 6, 2, "3 agents + 2 obst"): 400.0,
}


def make_scenes(num_drones: int, count: int) -> list[dict]:
    """Seeded observations of drone 0 in the position exchange (after a random 0-20 steps)."""
    env = parallel_env(
        scenario="position_exchange",
        num_drones=num_drones,
        num_obstacles=2,
        radius=3.0,
        perception="oracle",
        terminate_on_collision=False,
    )
    scenes = []
    for seed in range(count):
        rng = np.random.default_rng(seed)
        obs, infos = env.reset(seed=seed)
        for _ in range(int(rng.integers(0, 21))):
            acts = {a: straight_to_goal(obs[a]) for a in env.agents if infos[a]["decision_due"]}
            obs, _, _, _, infos = env.step(acts)
            if not env.agents:
                obs, infos = env.reset(seed=seed)
        scenes.append(obs["drone_0"])
    return scenes


def bench_solves(scenes: dict[str, list[dict]]) -> list[dict]:
    rows = []
    for env_name, obs_list in scenes.items():
        for name, variant, trajs, processes in PLANNERS:
            expert = Expert(ExpertConfig(variant=variant, num_trajs=trajs, solve_processes=processes))
            expert.solve(obs_list[0])  # warm-up: builds the NLP of this shape (in every process)
            expert.solve(obs_list[-1])
            desc = f"{env_name} {name} x{trajs} ({processes} proc)"
            labels = [expert.solve(o) for o in tqdm(obs_list, desc=desc, leave=False)]
            expert.close()
            times = np.array([lab.solve_time for lab in labels]) * 1e3
            costs = [lab.costs[0] for lab in labels if lab.ok]
            rows.append(
                {
                    "env": env_name,
                    "planner": name,
                    "variant": variant,
                    "trajs": trajs,
                    "processes": processes,
                    "median_ms": float(np.median(times)),
                    "p90_ms": float(np.percentile(times, 90)),
                    "optimal": float(np.mean([lab.status == "optimal" for lab in labels])),
                    "statuses": {
                        s: sum(lab.status == s for lab in labels)
                        for s in ("optimal", "feasible", "infeasible", "timeout", "error")
                    },
                    "cost": float(np.median(costs)) if costs else float("nan"),
                    "build_s": expert.build_seconds,
                    "scenes": len(labels),
                }
            )
    return rows


def bench_flights(seeds: int) -> list[dict]:
    rows = []
    cases = [
        ("single trefoil", {"scenario": "single_trefoil"}),
        (
            "1 agent + 2 obst exchange",
            {"scenario": "position_exchange", "num_drones": 1, "num_obstacles": 2, "radius": 3.0},
        ),
    ]
    planner = ExpertPlanner(Expert(ExpertConfig(variant="parm_star")))
    for name, kwargs in cases:
        env = parallel_env(perception="oracle", latency_mode="measured", deconfliction=True, **kwargs)
        results = []
        for seed in tqdm(range(seeds), desc=f"flights {name}", leave=False):
            obs, infos = env.reset(seed=seed)
            planner.warm_up(obs)  # NLP building is not planning time
            while env.agents:
                obs, _, _, _, infos = env.step(planner.actions(env, obs, infos))
            results.append(env.metrics())
        ok = [r for r in results if r["success"]]
        rows.append(
            {
                "case": name,
                "seeds": seeds,
                "success": len(ok),
                "fov_rate": float(np.mean([r["fov_rate"] for r in results])),
                "travel_time": float(np.mean([r["travel_time"] for r in ok])) if ok else float("nan"),
                "compute_ms": float(np.median([r["compute_time_median_ms"] for r in results])),
                "collisions": int(
                    sum(r["collisions_drone_obstacle"] + r["collisions_drone_drone"] for r in results)
                ),
            }
        )
    return rows


def to_markdown(solves: list[dict], flights: list[dict], scenes: int) -> str:
    lines = [
        "# Expert benchmark",
        "",
        f"`python -m experts.bench --scenes {scenes}` on a {os.cpu_count()}-core machine,",
        f"{time.strftime('%Y-%m-%d')}. Solve time is the whole `Expert.solve` call (guess ranking,",
        "all IPOPT runs, conversion), after warm-up solves that build the NLP of each shape. *procs*:",
        "the processes solving guesses (`ExpertConfig.solve_processes`; 1: this one, on one core);",
        "the labels do not depend on it.",
        "",
        "| env | planner | trajs | procs | median [ms] | p90 [ms] | optimal [%] | statuses | median cost "
        "| target |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in solves:
        target = TARGET_MS.get((r["variant"], r["trajs"], r["processes"], r["env"]))
        verdict = (
            ""
            if target is None
            else (f"<= {target:.0f} ms: " + ("met" if r["median_ms"] <= target else "**missed**"))
        )
        st = ", ".join(f"{k} {v}" for k, v in r["statuses"].items() if v)
        lines.append(
            f"| {r['env']} | {r['planner']} | {r['trajs']} | {r['processes']} | {r['median_ms']:.1f} "
            f"| {r['p90_ms']:.1f} "
            f"| {100 * r['optimal']:.0f} | {st} | {r['cost']:.1f} | {verdict} |"
        )
    lines += ["", f"NLP build time per shape: up to {max(r['build_s'] for r in solves):.1f} s (once).", ""]
    if flights:
        lines += [
            "## Flights (PARM*, 1 trajectory, measured latency, deconfliction on, perfect prediction)",
            "",
            "| case | seeds | reached goal without collision | FOV rate [%] | travel time [s] "
            "| median compute [ms] |",
            "|---|---|---|---|---|---|",
        ]
        for r in flights:
            lines.append(
                f"| {r['case']} | {r['seeds']} | {r['success']} / {r['seeds']} | {100 * r['fov_rate']:.1f} "
                f"| {r['travel_time']:.2f} | {r['compute_ms']:.1f} |"
            )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=50)
    parser.add_argument("--flights", type=int, default=20, help="seeds per flight case (0: skip)")
    parser.add_argument("--out", default=None, help="also write the tables to this file")
    args = parser.parse_args(argv)
    if args.scenes < 1 or args.flights < 0:
        parser.error("--scenes must be >= 1 and --flights >= 0")
    scenes = {name: make_scenes(n, args.scenes) for name, n in ENVS.items()}
    solves = bench_solves(scenes)
    flights = bench_flights(args.flights) if args.flights else []
    text = to_markdown(solves, flights, args.scenes)
    print(text)
    if args.out:
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(text)
        print(f"written to {out}")


if __name__ == "__main__":
    main()
