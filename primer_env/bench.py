"""Environment throughput: env steps per second with random actions, and where a step's time goes.

    python -m primer_env.bench [--steps 2000] [--repeats 3] [--drones 1 3 8 16 32 64] [--obstacles 2]

Position exchange (the default 3 m circle, grown to ``0.06 n`` m beyond 50 drones so that they
start apart), deconfliction on, small random actions (the drones stay in the arena, so the checks
run). Runs in this process on one core (BLAS threads pinned to 1). For each drone count it prints
the median over ``--repeats`` timed runs of env steps/s and agent-steps/s (steps/s times
the drones), the wall time per drone-step, and, from one further run with a timer around each
stage, the share of a step spent in each :data:`STAGES` entry (the timers cost a little, so the
shares come from their own run). A benchmark, not a test.
"""

from __future__ import annotations

import os

# One core: BLAS threads must be pinned before numpy loads.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import functools  # noqa: E402
import time  # noqa: E402
from collections import defaultdict  # noqa: E402
from collections.abc import Callable, Iterator  # noqa: E402
from contextlib import contextmanager  # noqa: E402

import numpy as np  # noqa: E402

#: The stages of a step, each the functions whose own time (less that of any other stage they
#: call) it counts, as (module, owner, attribute); the rest of ``env.step`` is "env API". The
#: substeps' kinematics (sampling, localization error, attitude, camera view, box overlaps, limit
#: checks) are one compiled call, counted as "dynamics".
STAGES: dict[str, tuple[tuple[str, str | None, str], ...]] = {
    "planning cycle": (("primer_env.simulation", "Swarm", "submit_all"),
                       ("primer_env.simulation", "Swarm", "fail"),
                       ("primer_env.simulation", "Swarm", "_run_events")),
    "perception": (("primer_env.simulation", "Swarm", "_detect"),
                   ("primer_env.simulation", "Swarm", "_share_tracks")),
    "dynamics": (("primer_env.simulation", "Swarm", "_sample_committed"),
                 ("primer_env.simulation", None, "substeps")),
    "metrics": (("primer_env.core.metrics", "EpisodeMetrics", "record"),
                ("primer_env.simulation", "Swarm", "_arrivals"),
                ("primer_env.simulation", "Swarm", "_stale_collisions")),
    "observation": (("primer_env.simulation", "Swarm", "observe_all"),
                    ("primer_env.simulation", "Swarm", "_prepare_contexts")),
}  # fmt: skip
OTHER = "env API"
#: Growth of the exchange circle beyond 50 drones (m per drone): starts 0.38 m apart, clear of the
#: 0.3 m of drone size and localization error; the default 3 m circle holds up to 62.
RADIUS_PER_DRONE = 0.06


def _stepper(num_drones: int, num_obstacles: int, seed: int) -> Callable[[], None]:
    """One env step with random actions per call (a new episode when the last one ended)."""
    from primer_env import parallel_env

    env = parallel_env(
        scenario="position_exchange",
        num_drones=num_drones,
        num_obstacles=num_obstacles,
        radius=max(3.0, RADIUS_PER_DRONE * num_drones),
        deconfliction=True,
    )
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    resets = [0]

    def step() -> None:
        if not env.agents:
            resets[0] += 1
            env.reset(seed=seed + 1000 * resets[0])
        env.step({a: rng.uniform(-0.1, 0.1, 22) for a in env.agents})

    return step


def steps_per_second(num_drones: int, num_obstacles: int, steps: int, seed: int = 0) -> float:
    """Env steps per wall-clock second over ``steps`` steps."""
    step = _stepper(num_drones, num_obstacles, seed)
    start = time.perf_counter()
    for _ in range(steps):
        step()
    return steps / (time.perf_counter() - start)


@contextmanager
def _stage_timers() -> Iterator[dict[str, float]]:
    """Wrap every :data:`STAGES` function with an exclusive timer for the block; yields the
    seconds per stage (filled as the block runs)."""
    import importlib

    spent: dict[str, float] = defaultdict(float)
    stack: list[list[float]] = []  # per open call: [time spent in nested stages]
    undo = []

    def timed(stage: str, fn: Callable) -> Callable:
        @functools.wraps(fn)
        def wrapper(*args, **kwargs):
            stack.append([0.0])
            start = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                elapsed = time.perf_counter() - start
                nested = stack.pop()[0]
                spent[stage] += elapsed - nested
                if stack:
                    stack[-1][0] += elapsed

        return wrapper

    for stage, targets in STAGES.items():
        for module_name, owner_name, attr in targets:
            module = importlib.import_module(module_name)
            owner = module if owner_name is None else getattr(module, owner_name)
            original = vars(owner)[attr]  # the class's own function, not a bound or inherited one
            setattr(owner, attr, timed(stage, original))
            undo.append((owner, attr, original))
    try:
        yield spent
    finally:
        for owner, attr, original in reversed(undo):
            setattr(owner, attr, original)


def stage_shares(num_drones: int, num_obstacles: int, steps: int, seed: int = 0) -> dict[str, float]:
    """The share of a step's wall time spent in each stage (and :data:`OTHER`), from one timed run."""
    step = _stepper(num_drones, num_obstacles, seed)
    with _stage_timers() as spent:
        start = time.perf_counter()
        for _ in range(steps):
            step()
        total = time.perf_counter() - start
    shares = {stage: spent.get(stage, 0.0) / total for stage in STAGES}
    shares[OTHER] = max(0.0, 1.0 - sum(shares.values()))
    return shares


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--steps", type=int, default=2000,
        help="env steps per timed run up to 7 drones (default 2000); n drones run steps // (n // 4)",
    )  # fmt: skip
    parser.add_argument("--repeats", type=int, default=3, help="timed runs per drone count (default 3)")
    parser.add_argument("--drones", type=int, nargs="+", default=[1, 3, 8, 16, 32, 64])
    parser.add_argument("--obstacles", type=int, default=2)
    args = parser.parse_args(argv)
    if args.steps < 1 or args.repeats < 1:
        parser.error("--steps and --repeats must be >= 1")
    if min(args.drones) < 1 or args.obstacles < 0:
        parser.error("--drones must be >= 1 and --obstacles >= 0")
    names = [*STAGES, OTHER]
    print(
        f"| drones | obstacles | steps/s (median of {args.repeats}) | agent-steps/s | ms per drone-step | "
        + " | ".join(f"{n} %" for n in names)
        + " |"
    )
    print("|---" * (5 + len(names)) + "|")
    for n in args.drones:
        steps = max(50, args.steps // max(1, n // 4))  # a similar wall time at every size
        rates = [steps_per_second(n, args.obstacles, steps, seed=r) for r in range(args.repeats)]
        med = float(np.median(rates))
        shares = stage_shares(n, args.obstacles, steps)
        cells = " | ".join(f"{100 * shares[name]:.0f}" for name in names)
        row = f"| {n} | {args.obstacles} | {med:,.0f} | {med * n:,.0f} | {1e3 / (med * n):.3f} | {cells} |"
        print(row, flush=True)


if __name__ == "__main__":
    main()
