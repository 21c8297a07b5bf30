"""A short seeded rollout of the environment with the straight-to-goal baseline; prints metrics.

    python -m primer_env.rollout [--scenario position_exchange] [--drones 3] [--obstacles 2]
                                 [--episodes 3] [--seed 0]

The main-job placeholder until the learning toolkit's ``primer_il.train`` exists.
"""

from __future__ import annotations

import argparse

import numpy as np

from primer_env import parallel_env
from primer_env.baseline import straight_to_goal
from primer_env.scenarios import SCENARIOS


def run(
    scenario: str, drones: int | None, obstacles: int | None, episodes: int, seed: int
) -> list[dict[str, float]]:
    env = parallel_env(scenario=scenario, num_drones=drones, num_obstacles=obstacles)
    results = []
    for ep in range(episodes):
        obs, infos = env.reset(seed=seed + ep)
        while env.agents:
            actions = {a: straight_to_goal(obs[a]) for a in env.agents if infos[a]["decision_due"]}
            obs, _, _, _, infos = env.step(actions)
        results.append(env.metrics())
    return results


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="position_exchange", choices=sorted(SCENARIOS))
    parser.add_argument("--drones", type=int, default=None)
    parser.add_argument("--obstacles", type=int, default=None)
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error("--episodes must be >= 1")
    results = run(args.scenario, args.drones, args.obstacles, args.episodes, args.seed)
    keys = [
        "success",
        "travel_time",
        "collisions_drone_drone",
        "collisions_drone_obstacle",
        "fov_rate",
        "max_cont_fov_frames",
        "transl_violation_rate",
        "yaw_violation_rate",
        "cost",
    ]
    print(
        f"scenario={args.scenario} episodes={args.episodes} "
        f"seeds={args.seed}..{args.seed + args.episodes - 1}"
    )
    print("| episode | " + " | ".join(keys) + " |")
    print("|---" * (len(keys) + 1) + "|")
    for ep, res in enumerate(results):
        print(f"| {ep} | " + " | ".join(f"{res[k]:.3g}" for k in keys) + " |")
    mean = {k: float(np.mean([r[k] for r in results])) for k in keys}
    print("| mean | " + " | ".join(f"{mean[k]:.3g}" for k in keys) + " |")


if __name__ == "__main__":
    main()
