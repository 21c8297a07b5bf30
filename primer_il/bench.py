"""Speed checks of the learning toolkit (printed, never asserted in tests).

    python -m primer_il.bench latency  [--checkpoint PATH] [--companion PATH ...] [--shipped]
                                       [--clearance M] [--samples 500] [--mirror both|on|off]
    python -m primer_il.bench labeling [--workers 2] [--states 48]

``latency``: the student's per-replan compute at batch 1 on one thread: the network forward
(observation to K candidates) and the shared selection, medians over observations recorded
from seeded episodes; plus the per-drone cost of the network over 8 and 32 drones at once. Both
network precisions (the int8 MLP, which flies by default, and fp32) are measured in the same run, each
with and without the reflected observation's candidates (``mirror``, on by default in flight).
``--companion`` adds a network whose candidates join the pool (``StudentPlanner(companions=...)``);
``--shipped`` times the planner that flies by default, the shipped policy with the shipped
companions and clearance (:mod:`primer_il.planner`; ``--clearance`` may still replace the
latter). Without a checkpoint the policy has random weights, which time like trained ones but
pick differently.
``labeling``: the same decision states labeled by the ``serial`` and the ``process`` executor
in one run (each warmed up first, so NLP building and pool start-up are not counted).
"""

from __future__ import annotations

import argparse
import functools
import time
from collections.abc import Sequence

import numpy as np
import torch

from experts.config import ExpertConfig
from experts.expert import Expert
from primer_il.evaluation import decision_states
from primer_il.executors import ProcessExecutor, SerialExecutor
from primer_il.inference import DEFAULT_PRECISION, PRECISIONS, Precision
from primer_il.planner import CLEARANCE, COMPANIONS, StudentPlanner
from primer_il.policy import StudentPolicy


def recorded_observations(n: int, scenario: str = "position_exchange", seed: int = 0) -> list[dict]:
    """``n`` decision-due observations from baseline-flown episodes of ``scenario``."""
    return decision_states({"scenario": scenario, "max_time": 10.0}, n, seed)


def _median_ms(samples: list[float]) -> float:
    return 1e3 * float(np.median(samples))


def latency(
    policy: StudentPolicy,
    samples: int,
    precision: Precision = DEFAULT_PRECISION,
    mirrors: tuple[bool, ...] = (True, False),
    companions: Sequence[StudentPolicy] = (),
    clearance: float = CLEARANCE,
) -> dict[str, float]:
    """Median milliseconds of the network, the selection and both, batch 1, one thread, for each
    ``mirror`` setting in ``mirrors`` (keys ``mirror_on/...``, ``mirror_off/...``). The settings
    take turns on every observation, so a change in the machine's load reaches them alike.
    ``network`` is every network's forward (``policy``'s and the ``companions``')."""
    torch.set_num_threads(1)
    # what flies: its forward, its selection
    planners = {
        m: StudentPlanner(policy, precision=precision, mirror=m, clearance=clearance, companions=companions)
        for m in mirrors
    }
    observations = recorded_observations(samples)
    times: dict[bool, tuple[list[float], list[float], list[float]]] = {m: ([], [], []) for m in mirrors}
    out: dict[str, float] = {}
    with torch.inference_mode():
        for obs in observations[:20]:  # warm-up
            for planner in planners.values():
                planner.choose(obs, planner.propose([obs])[0])
        for obs in observations:
            for m, planner in planners.items():
                t0 = time.perf_counter()
                cand = planner.propose([obs])[0]
                t1 = time.perf_counter()
                planner.choose(obs, cand)
                t2 = time.perf_counter()
                net, sel, total = times[m]
                net.append(t1 - t0)
                sel.append(t2 - t1)
                total.append(t2 - t0)
        for m, planner in planners.items():
            net, sel, total = times[m]
            key = f"mirror_{'on' if m else 'off'}"
            out |= {
                f"{key}/network_ms": _median_ms(net),
                f"{key}/selection_ms": _median_ms(sel),
                f"{key}/total_ms": _median_ms(total),
                f"{key}/total_p90_ms": 1e3 * float(np.percentile(total, 90)),
            }
            for batch in (8, 32):
                per = []
                for start in range(0, len(observations) - batch + 1, batch):
                    t0 = time.perf_counter()
                    planner.propose(observations[start : start + batch])
                    per.append((time.perf_counter() - t0) / batch)
                out[f"{key}/network_per_drone_batch{batch}_ms"] = _median_ms(per)
    return out


def labeling(workers: int, states: int) -> dict[str, float]:
    """Seconds to label ``states`` observations serially and with ``workers`` processes."""
    observations = recorded_observations(states, scenario="random")
    make = functools.partial(Expert, ExpertConfig())
    serial = SerialExecutor(make)
    serial.map(observations[:2])
    t0 = time.perf_counter()
    serial.map(observations)
    t_serial = time.perf_counter() - t0
    pool = ProcessExecutor(make, workers)
    try:
        pool.map(observations[: 2 * workers])
        t0 = time.perf_counter()
        pool.map(observations)
        t_pool = time.perf_counter() - t0
    finally:
        pool.close()
    return {"serial_s": t_serial, "process_s": t_pool, "speedup": t_serial / t_pool}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="what", required=True)
    lat = sub.add_parser("latency", help="student compute per replan")
    lat.add_argument("--checkpoint", default=None, help="a policy checkpoint (default: random weights)")
    lat.add_argument(
        "--companion", action="append", default=[], help="a companion network's checkpoint (repeatable)"
    )
    lat.add_argument(
        "--shipped", action="store_true", help="the shipped planner: shipped policy, companions, clearance"
    )
    lat.add_argument("--clearance", type=float, default=CLEARANCE, help=f"m (default {CLEARANCE})")
    lat.add_argument("--samples", type=int, default=500)
    lat.add_argument("--precision", choices=("both", *PRECISIONS), default="both")
    lat.add_argument("--mirror", choices=("both", "on", "off"), default="both")
    lab = sub.add_parser("labeling", help="serial vs process executor")
    lab.add_argument("--workers", type=int, default=2)
    lab.add_argument("--states", type=int, default=48)
    args = parser.parse_args(argv)
    if args.what == "latency":
        if args.samples < 40:
            parser.error("--samples must be >= 40")
        if args.shipped and (args.checkpoint or args.companion):
            parser.error("--shipped takes the shipped files: give it without --checkpoint and --companion")
        if not (0 <= args.clearance < float("inf")):  # nan fails too
            parser.error(f"--clearance must be a finite number >= 0 (m), got {args.clearance}")
        from primer_il.checkpoint import PRETRAINED, load_policy

        checkpoint = str(PRETRAINED) if args.shipped else args.checkpoint
        policy = load_policy(checkpoint) if checkpoint else StudentPolicy()
        companions = [load_policy(c) for c in (COMPANIONS if args.shipped else args.companion)]
        precisions = PRECISIONS[::-1] if args.precision == "both" else (args.precision,)
        mirrors = {"both": (True, False), "on": (True,), "off": (False,)}[args.mirror]
        print(
            f"student latency, batch 1, 1 thread, {args.samples} observations (median ms); "
            f"policy {checkpoint or 'random weights'}, {len(companions)} companion(s), "
            f"clearance {args.clearance} m:"
        )
        result = {}
        for p in precisions:
            times = latency(policy, args.samples, p, mirrors, companions, args.clearance)
            result |= {f"{p}/{k}": v for k, v in times.items()}
    else:
        if args.workers < 1 or args.states < 2 * args.workers:
            parser.error("--workers must be >= 1 and --states >= 2 x workers")
        result = labeling(args.workers, args.states)
        print(f"labeling {args.states} states (PARM*, 1 trajectory), serial vs {args.workers} processes:")
    for key, val in result.items():
        print(f"  {key}: {val:.3f}")


if __name__ == "__main__":
    main()
