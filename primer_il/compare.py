"""Compare planners flown on the same seeds: ``python -m primer_il.compare REF.json OTHER.json ...``.

Each file is an output of ``python -m primer_il.evaluate ... output=FILE``. For every file this
prints its summary (episodes, success, travel over the episodes in which every drone arrived,
mean and median cost, the cost's terms), and the
per-seed difference of its cost from ``REF``'s on the seeds that both hold: the mean with its
standard error, over all common seeds and over those where both planners succeeded. The closed
loop makes single episodes' costs noisy (the final-position term alone varies by several points
from seed to seed), so a gap between two planners is only meaningful with its standard error,
and only on seeds that both flew.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from primer_il.evaluation import mean_travel_time

#: The episode fields that the comparison reads.
REQUIRED = ("seed", "cost", "success", "travel_time", "all_arrived")
#: The cost's terms that the summary lists (``primer_env.core.metrics``).
TERMS = ("cost_time", "cost_final", "cost_fov", "cost_yaw")


@dataclass(frozen=True)
class Paired:
    """The per-seed cost difference ``other - ref`` on ``n`` common seeds: mean, standard error
    (0 when n < 2) and the mean as a percentage of the magnitude of ``ref``'s mean cost on those
    seeds (NaN when that is 0)."""

    n: int
    mean: float
    stderr: float
    percent: float


def load_episodes(path: str | Path) -> dict[int, dict[str, float]]:
    """The episodes of an evaluate output file, by seed; raises ``ValueError`` naming the file."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{str(path)!r} does not exist (expected a primer_il.evaluate output=FILE)")
    try:
        episodes = json.loads(path.read_text())["episodes"]
        for e in episodes:
            missing = [k for k in REQUIRED if k not in e]
            if missing:
                raise KeyError(f"an episode lacks {', '.join(missing)}")
        return {int(e["seed"]): e for e in episodes}
    except (json.JSONDecodeError, KeyError, TypeError) as exc:
        raise ValueError(f"{str(path)!r} is not a primer_il.evaluate output file ({exc!r})") from None


def paired(ref: dict[int, dict], other: dict[int, dict], both_succeeded: bool = False) -> Paired:
    """``other``'s cost minus ``ref``'s on their common seeds (optionally only where both
    succeeded); raises ``ValueError`` when there is no such seed."""
    seeds = sorted(set(ref) & set(other))
    if both_succeeded:
        seeds = [s for s in seeds if ref[s]["success"] and other[s]["success"]]
    if not seeds:
        raise ValueError("the two files have no seed in common" + (" where both succeeded" * both_succeeded))
    diff = np.array([other[s]["cost"] - ref[s]["cost"] for s in seeds])
    mean = float(diff.mean())
    base = float(np.mean([ref[s]["cost"] for s in seeds]))
    stderr = float(diff.std(ddof=1) / np.sqrt(len(diff))) if len(diff) > 1 else 0.0
    # Of the reference's magnitude: a negative mean cost (the FOV term can outweigh the rest in
    # clutter) would flip the sign of the percentage.
    percent = 100.0 * mean / abs(base) if base != 0 else float("nan")
    return Paired(len(diff), mean, stderr, percent)


def summary_line(name: str, episodes: dict[int, dict]) -> str:
    values = list(episodes.values())
    cost = np.array([e["cost"] for e in values])
    terms = ", ".join(f"{t[5:]} {np.mean([e.get(t, np.nan) for e in values]):.2f}" for t in TERMS)
    return (
        f"{name}: {len(values)} episodes, success {np.mean([e['success'] for e in values]):.1%}, "
        f"travel {mean_travel_time(values):.2f} s (the {sum(bool(e['all_arrived']) for e in values)} "
        f"arrived), cost mean {cost.mean():.2f} "
        f"/ median {np.median(cost):.2f} ({terms})"
    )


def paired_line(p: Paired, label: str) -> str:
    return f"{label} ({p.n} seeds): {p.mean:+.2f} +- {p.stderr:.2f} ({p.percent:+.1f} % of the reference)"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="primer_il.compare", description=__doc__.splitlines()[0])
    parser.add_argument("reference", help="evaluate output of the reference planner (e.g. PARM*)")
    parser.add_argument("others", nargs="+", help="evaluate outputs to compare with it")
    args = parser.parse_args(argv)
    try:
        ref = load_episodes(args.reference)
        print(summary_line(args.reference, ref))
        for name in args.others:
            other = load_episodes(name)
            print(summary_line(name, other))
            print("  vs reference, " + paired_line(paired(ref, other), "all common seeds"))
            try:
                print("  vs reference, " + paired_line(paired(ref, other, True), "both succeeded"))
            except ValueError as exc:
                print(f"  vs reference, both succeeded: {exc}")
    except ValueError as exc:
        print(f"primer_il.compare: error: {exc}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
