"""How much more a student's pick costs than the expert's label, on a run's recorded states.

    python -m primer_il.regret RUN_DIR [--count 6000] [--checkpoint PATH|shipped ...]

The states are a fixed draw of ``count`` labelled samples from the DAgger shards of ``RUN_DIR``
(each an observation and PARM*'s solutions). Each policy (by default the shipped one) proposes
its candidates for every state, the student's selection picks one as it does in flight
(:class:`~primer_il.planner.StudentPlanner`: its repairs and the mirror; each policy alone, with
no companion and no clearance, so that its own candidates are measured), and the pick and the
label's best solution are scored by the selection's own scorer (:func:`experts.selection.evaluate`,
the expert's cost on 25 samples) for the same state. Printed per policy: how many picks are
infeasible where the label is feasible (the planner would keep its committed plan), and, where
both are feasible, the pick's cost and plan duration over the label's (medians, and the cost's
5 %-trimmed mean: a few labels are poor local minima, so a plain mean follows them). For every
policy after the first, the per-state difference of that cost from the first policy's, with a
bootstrap standard error.

This is an offline measure of candidate quality: no flight, so neither the closed loop's noise
(the final term's lottery, where the rare collisions fall) nor what a pick leads to is in it.
Given PARM*'s label as a candidate, the shipped planner flies the single trefoil within noise of
PARM*, so the candidates are where the gap to the expert lies (docs/training.md); this
ranks policies on that in about a minute each, with standard errors of a few hundredths, where
flights need hundreds of episodes per policy. Check a policy that it ranks well in flight too.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from experts.selection import evaluate, select_checked
from primer_env.core.trajectory import duration_from_action
from primer_env.observation import OBS_KEYS
from primer_il.dataset import ShardStore

if TYPE_CHECKING:
    from primer_il.planner import StudentPlanner

FloatArray = NDArray[np.float64]
#: Share cut from each tail of the per-state differences before averaging them.
TRIM = 0.05
#: Observations per forward of the network.
BATCH = 64


@dataclass(frozen=True)
class Regret:
    """One policy's picks against the labels, per state (``NaN`` where either is infeasible).

    Attributes:
        cost: the pick's cost minus the label's.
        duration: the pick's plan duration minus the label's (s).
        label_feasible: whether the label is free of collision and within every limit.
        pick_feasible: the same for the pick.
    """

    cost: FloatArray
    duration: FloatArray
    label_feasible: NDArray[np.bool_]
    pick_feasible: NDArray[np.bool_]

    @property
    def infeasible_picks(self) -> int:
        """States where the label is feasible and the pick is not."""
        return int(np.sum(self.label_feasible & ~self.pick_feasible))


def load_states(run_dir: str | Path, count: int, seed: int = 0) -> tuple[list[dict], FloatArray]:
    """``count`` labelled states of a run (a fixed draw by ``seed``, in shard order) and each one's
    best label ``(count, 22)``; raises ``ValueError`` naming what is missing."""
    if not isinstance(count, int) or isinstance(count, bool) or count < 1:
        raise ValueError(f"count must be an integer >= 1, got {count!r}")
    manifest = Path(run_dir) / "shards" / "manifest.json"
    if not manifest.is_file():
        raise ValueError(f"{str(run_dir)!r} is not a training run directory (no {manifest})")
    data = ShardStore(manifest.parent).load()  # every round, slot sets padded to the widest
    solved = np.flatnonzero(data["expert_mask"][:, 0] > 0.5)
    if not len(solved):
        raise ValueError(f"{str(run_dir)!r} holds no solved label")
    rng = np.random.default_rng(seed)
    chosen = np.sort(rng.choice(solved, size=min(count, len(solved)), replace=False))
    states = [{k: data[k][i].astype(float) for k in OBS_KEYS} for i in chosen]
    return states, data["expert_actions"][chosen, 0].astype(float)


def regret(planner: StudentPlanner, states: list[dict], labels: FloatArray) -> Regret:
    """``planner``'s picks on ``states`` against ``labels`` (one label ``(22,)`` per state)."""
    n = len(states)
    candidates = np.concatenate([planner.propose(states[i : i + BATCH]) for i in range(0, n, BATCH)])
    cost, duration = np.full(n, np.nan), np.full(n, np.nan)
    label_ok, pick_ok = np.zeros(n, bool), np.zeros(n, bool)
    for i, (obs, cand, label) in enumerate(zip(states, candidates, labels, strict=True)):
        pick = select_checked(obs, cand, planner.selection_config, planner.repairs)
        scores = evaluate(obs, np.stack([pick.action, label]), planner.selection_config)
        pick_ok[i], label_ok[i] = (scores.collision <= 0.0) & (scores.violation <= 0.0)
        if pick_ok[i] and label_ok[i]:
            cost[i] = scores.cost[0] - scores.cost[1]
            duration[i] = duration_from_action(pick.action[21]) - duration_from_action(label[21])
    return Regret(cost, duration, label_ok, pick_ok)


def trimmed_mean(x: FloatArray, cut: float = TRIM) -> float:
    """The mean of ``x`` without its ``cut`` lowest and highest shares."""
    lo, hi = np.quantile(x, [cut, 1.0 - cut])
    return float(x[(x >= lo) & (x <= hi)].mean())


def bootstrap_se(x: FloatArray, draws: int = 500, seed: int = 1) -> float:
    """The bootstrap standard error of :func:`trimmed_mean` (a fixed draw)."""
    boot = np.random.default_rng(seed).choice(x, size=(draws, len(x)))
    return float(np.std([trimmed_mean(b) for b in boot]))


def summary_line(name: str, r: Regret, first: tuple[str, Regret] | None = None) -> str:
    both = ~np.isnan(r.cost)
    if not both.any():
        return f"{name}: no state where both the pick and the label are feasible"
    line = (
        f"{name}: pick infeasible in {r.infeasible_picks} of the {int(r.label_feasible.sum())} "
        f"states with a feasible label; over the label: cost median {np.median(r.cost[both]):+.3f}, "
        f"trimmed mean {trimmed_mean(r.cost[both]):+.3f}, duration median "
        f"{np.median(r.duration[both]):+.3f} s"
    )
    if first is not None:
        pair = both & ~np.isnan(first[1].cost)
        diff = r.cost[pair] - first[1].cost[pair]
        if len(diff) < 2:
            return line + f"; against {first[0]}: fewer than 2 states where both are feasible"
        line += (
            f"; against {first[0]} on {int(pair.sum())} states: median {np.median(diff):+.3f}, "
            f"trimmed mean {trimmed_mean(diff):+.3f} +- {bootstrap_se(diff):.3f}"
        )
    return line


def main(argv: list[str] | None = None) -> None:
    from primer_il.planners import build_planner

    parser = argparse.ArgumentParser(prog="primer_il.regret", description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", help="a training run directory (its shards/ are the states)")
    parser.add_argument("--count", type=int, default=6000, help="states drawn (default 6000)")
    parser.add_argument(
        "--checkpoint",
        action="append",
        help="a policy checkpoint, or 'shipped' for the pretrained policy (repeat for several; "
        "default: shipped)",
    )
    args = parser.parse_args(argv)
    try:
        states, labels = load_states(args.run_dir, args.count)
        print(f"{args.run_dir}: {len(states)} labelled states")
        first = None
        for name in args.checkpoint or ["shipped"]:
            path = None if name == "shipped" else name
            planner = build_planner("primer", checkpoint=path, companions=[], clearance=0.0)
            result = regret(planner, states, labels)
            print(summary_line(name, result, first), flush=True)
            first = first or (name, result)
    except (ValueError, FileNotFoundError) as exc:
        print(f"primer_il.regret: error: {exc}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
