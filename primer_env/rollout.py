"""A short seeded rollout of the environment with the straight-to-goal baseline; prints metrics.

    python -m primer_env.rollout [--scenario position_exchange] [--drones 3] [--obstacles 2]
                                 [--episodes 3] [--seed 0] [--snapshot PATH --snapshot-at 2.0]

``--snapshot`` saves the ``rgb_array`` frame of the first episode at ``--snapshot-at`` seconds.
The main-job placeholder until the learning toolkit's ``primer_il.train`` exists.
"""

from __future__ import annotations

import argparse

import numpy as np

from primer_env import parallel_env
from primer_env.baseline import straight_to_goal
from primer_env.scenarios import SCENARIOS

KEYS = [
    "success", "travel_time", "collisions_drone_drone", "collisions_drone_obstacle", "collisions_stale_track",
    "fov_rate", "max_cont_fov_frames", "transl_violation_rate", "yaw_violation_rate", "cost",
]  # fmt: skip


def run(
    scenario: str,
    drones: int | None,
    obstacles: int | None,
    episodes: int,
    seed: int,
    snapshot: str | None = None,
    snapshot_at: float = 2.0,
) -> list[dict[str, float]]:
    """Fly ``episodes`` seeded episodes with the baseline; returns each episode's metrics."""
    env = parallel_env(
        scenario=scenario,
        num_drones=drones,
        num_obstacles=obstacles,
        render_mode="rgb_array" if snapshot else None,
    )
    results = []
    for ep in range(episodes):
        obs, infos = env.reset(seed=seed + ep)
        while env.agents:
            actions = {a: straight_to_goal(obs[a]) for a in env.agents if infos[a]["decision_due"]}
            obs, _, _, _, infos = env.step(actions)
            if snapshot and ep == 0 and abs(env.swarm.t - snapshot_at) < 1e-6:
                _save_png(env.render(), snapshot)
        results.append(env.metrics())
    env.close()
    return results


def _save_png(frame: np.ndarray, path: str) -> None:
    import matplotlib.pyplot as plt

    plt.imsave(path, frame)
    print(f"saved {path}")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="position_exchange", choices=sorted(SCENARIOS))
    parser.add_argument("--drones", type=int, default=None)
    parser.add_argument("--obstacles", type=int, default=None)
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--snapshot", default=None, help="save a rendered frame (PNG) here")
    parser.add_argument("--snapshot-at", type=float, default=2.0, help="sim time of the frame, s")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error("--episodes must be >= 1")
    if args.snapshot_at <= 0 or abs(args.snapshot_at * 10 - round(args.snapshot_at * 10)) > 1e-9:
        parser.error("--snapshot-at must be a positive multiple of the 0.1 s decision step")
    results = run(args.scenario, args.drones, args.obstacles, args.episodes, args.seed,
                  args.snapshot, args.snapshot_at)  # fmt: skip
    last = args.seed + args.episodes - 1
    print(f"scenario={args.scenario} episodes={args.episodes} seeds={args.seed}..{last}")
    print("| episode | " + " | ".join(KEYS) + " |")
    print("|---" * (len(KEYS) + 1) + "|")
    for ep, res in enumerate(results):
        print(f"| {ep} | " + " | ".join(f"{res[k]:.3g}" for k in KEYS) + " |")
    mean = {k: float(np.mean([r[k] for r in results])) for k in KEYS}
    print("| mean | " + " | ".join(f"{mean[k]:.3g}" for k in KEYS) + " |")


if __name__ == "__main__":
    main()
