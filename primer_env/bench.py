"""Environment throughput: env steps per second with random actions, deconfliction on.

    python -m primer_env.bench [--steps 2000] [--drones 1 3 8 32] [--obstacles 2]

Runs in this process on one core (set OMP/MKL threads to 1 for a fair one-core figure). Prints the
median over ``--repeats`` timed runs for each drone count. A benchmark, not a test.
"""

from __future__ import annotations

import os

# One core: BLAS threads must be pinned before numpy loads.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402


def steps_per_second(num_drones: int, num_obstacles: int, steps: int, seed: int = 0) -> float:
    from primer_env import parallel_env

    env = parallel_env(
        scenario="position_exchange",
        num_drones=num_drones,
        num_obstacles=num_obstacles,
        deconfliction=True,
    )
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    done = 0
    start = time.perf_counter()
    while done < steps:
        if not env.agents:
            env.reset(seed=seed + done)
        # Small random trajectories keep the drones in the arena, so checks really run.
        actions = {a: rng.uniform(-0.1, 0.1, 22) for a in env.agents}
        env.step(actions)
        done += 1
    return steps / (time.perf_counter() - start)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--drones", type=int, nargs="+", default=[1, 3, 8, 32])
    parser.add_argument("--obstacles", type=int, default=2)
    args = parser.parse_args(argv)
    if args.steps < 1 or args.repeats < 1:
        parser.error("--steps and --repeats must be >= 1")
    print(f"| drones | obstacles | steps/s (median of {args.repeats}) | sim s per wall s |")
    print("|---|---|---|---|")
    for n in args.drones:
        rates = [steps_per_second(n, args.obstacles, args.steps, seed=r) for r in range(args.repeats)]
        med = float(np.median(rates))
        print(f"| {n} | {args.obstacles} | {med:,.0f} | {med * 0.1:,.0f} |", flush=True)


if __name__ == "__main__":
    main()
