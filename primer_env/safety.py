"""Deconfliction safety trials: random proposals, delays and localization error, count collisions.

    python -m primer_env.safety [--episodes 2000] [--drones 4] [--steps 40]

Each trial flies ``drones`` drones on a small circle with no obstacles; every decision-due drone
proposes a random trajectory that stays near the circle, so paths cross often. Communication
delays are random in ``[0, delta_max]`` and every drone has a drifting localization error within its
bound. With deconfliction on, committed plans must never collide (true positions, box overlap);
the same trials with deconfliction off show that collisions do happen (the check is not vacuous).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class TrialResult:
    collisions: int  # drone-drone pair-samples in collision
    submitted: int
    committed: int


def safety_trial(
    seed: int,
    deconfliction: bool,
    drones: int = 4,
    steps: int = 40,
    delta_max: float = 0.05,
    loc_error_bound: float = 0.05,
) -> TrialResult:
    """One seeded episode; returns the collision count and how many plans were committed."""
    from primer_env import parallel_env

    env = parallel_env(
        scenario="position_exchange",
        num_drones=drones,
        num_obstacles=0,
        radius=1.0,
        delta_max=delta_max,
        loc_error_bound=loc_error_bound,
        loc_error_sigma=0.1,
        deconfliction=deconfliction,
        terminate_on_collision=False,
        max_cycles=steps,
        compute_latency=0.03,
    )
    rng = np.random.default_rng(seed)
    _, infos = env.reset(seed=seed)
    submitted = 0
    while env.agents:
        actions = {}
        for a in env.agents:
            if infos[a]["decision_due"]:
                act = rng.uniform(-1.0, 1.0, 22)
                act[:15] *= 0.06  # free points within 1.5 m of A
                act[21] = rng.uniform(-1.0, -0.6)  # 0.3-1.4 s: fast, crossing moves
                actions[a] = act
        submitted += len(actions)
        _, _, _, _, infos = env.step(actions)
    metrics = env.metrics()
    return TrialResult(int(metrics["collisions_drone_drone"]), submitted, int(metrics["plans_committed"]))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=2000)
    parser.add_argument("--drones", type=int, default=4)
    parser.add_argument("--steps", type=int, default=40)
    args = parser.parse_args(argv)
    if args.episodes < 1 or args.drones < 2 or args.steps < 1:
        parser.error("--episodes and --steps must be >= 1, --drones >= 2")
    for on in (True, False):
        results = [safety_trial(s, on, args.drones, args.steps) for s in range(args.episodes)]
        hit = sum(r.collisions > 0 for r in results)
        rate = sum(r.committed for r in results) / max(1, sum(r.submitted for r in results))
        print(
            f"deconfliction={'on ' if on else 'off'}: episodes with a drone-drone collision "
            f"{hit}/{args.episodes}, collision samples {sum(r.collisions for r in results)}, "
            f"plans committed {rate:.1%}"
        )


if __name__ == "__main__":
    main()
