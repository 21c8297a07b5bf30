"""A/B of the selection's compiled scoring loop: a reference version against the working tree's.

    .venv/bin/python docs/results/checks/s30/scoring_ab.py [--ref COMMIT] [--states 150] [--repeats 5]

Records every call of ``experts.scoring.score_candidates`` that the shipped planner's picks make
on decision states of the three benchmark scenarios (single trefoil, 1 + 2 and 3 + 2 exchanges),
then, for each recorded call, runs the reference loop (``experts/scoring.py`` at ``--ref``,
loaded from git) and the working tree's in turns and prints: how many calls gave different
outputs (any bit of cost, collision, violation or peak ratio), the largest differences, and the
median time per call of each version (one thread; the versions alternate on every call, so a
drift in the machine's speed reaches both alike).
"""

from __future__ import annotations

import argparse
import importlib.util
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

import experts.scoring
import experts.selection
from primer_il.evaluate import build_planner
from primer_il.evaluation import decision_states

SCENARIOS = (
    {"scenario": "single_trefoil", "max_time": 10.0},
    *(
        {"scenario": "position_exchange", "num_drones": n, "num_obstacles": 2, "radius": 3.0}
        | {"obstacle_size": 0.5, "v_max": 2.0, "a_max": 10.0, "j_max": 30.0, "max_time": 10.0}
        for n in (1, 3)
    ),
)


def reference_loop(commit: str):
    """``score_candidates`` of ``experts/scoring.py`` at ``commit``, compiled from a temporary copy."""
    source = subprocess.run(
        ["git", "show", f"{commit}:experts/scoring.py"], check=True, capture_output=True, text=True
    ).stdout
    path = Path(tempfile.mkdtemp()) / "scoring_reference.py"
    path.write_text(source)
    spec = importlib.util.spec_from_file_location("scoring_reference", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.score_candidates


def recorded_calls(states: int) -> list[tuple]:
    """The arguments of every scoring call made by the shipped planner's picks on ``states``
    decision states per scenario."""
    calls: list[tuple] = []
    real = experts.selection.score_candidates

    def recording(*args):
        calls.append(tuple(np.array(a) if isinstance(a, np.ndarray) else a for a in args))
        return real(*args)

    planner = build_planner("primer")  # the shipped planner, as the benchmark flies it
    experts.selection.score_candidates = recording
    try:
        for i, env_config in enumerate(SCENARIOS):
            for obs in decision_states(env_config, states, seed=30_000 + i):
                planner.choose(obs, planner.propose([obs])[0])
    finally:
        experts.selection.score_candidates = real
    return calls


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ref", default="HEAD")
    parser.add_argument("--states", type=int, default=150)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    torch.set_num_threads(1)
    ref, new = reference_loop(args.ref), experts.scoring.score_candidates
    calls = recorded_calls(args.states)
    print(f"{len(calls)} scoring calls recorded ({args.states} states per scenario)")
    for call in calls[:5]:  # compile / warm both
        ref(*call), new(*call)
    differ, worst = 0, np.zeros(4)
    times = {"ref": [], "new": []}
    for call in calls:
        a, b = ref(*call), new(*call)
        gaps = [float(np.max(np.abs(x - y))) if len(x) else 0.0 for x, y in zip(a, b, strict=True)]
        same = all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
        differ += not same
        worst = np.maximum(worst, gaps)
        for _ in range(args.repeats):
            for name, fn in (("ref", ref), ("new", new)):
                t0 = time.perf_counter()
                fn(*call)
                times[name].append(time.perf_counter() - t0)
    print(f"calls whose outputs differ in any bit: {differ} of {len(calls)}")
    print("largest |difference| of cost, collision, violation, peak ratio:", *(f"{g:.3g}" for g in worst))
    k = np.array([len(c[0]) for c in calls])
    between = sum(c[-1] for c in calls)
    print(f"candidates per call: median {np.median(k):.0f}, between-sample test in {between} calls")
    for name, values in times.items():
        label = args.ref if name == "ref" else "working tree"
        median, mean = 1e3 * np.median(values), 1e3 * np.mean(values)
        print(f"{name} ({label}): median {median:.4f} ms per call, mean {mean:.4f}")
    print(f"ratio of medians new / ref: {np.median(times['new']) / np.median(times['ref']):.3f}")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
