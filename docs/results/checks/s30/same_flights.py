"""Whether a re-flown benchmark run repeats the published episodes of a planner, field for field.

    .venv/bin/python docs/results/checks/s30/same_flights.py PUBLISHED.json RERUN.json [PLANNER]

Compares every episode of ``RERUN.json`` (a ``results.json`` of ``python -m primer_il.benchmark``)
with the published episode of the same cell and seed in ``PUBLISHED.json``, on every field but
the measured compute times, for the cells whose key names ``PLANNER`` (default ``PRIMER``).
"""

from __future__ import annotations

import json
import sys

MEASURED = {"compute_time_median_ms", "compute_time_mean_ms"}


def main() -> None:
    published, rerun = (json.load(open(path))["episodes"] for path in sys.argv[1:3])
    planner = sys.argv[3] if len(sys.argv) > 3 else "PRIMER"
    for key, episodes in rerun.items():
        if planner not in key:
            continue
        reference = {e["seed"]: e for e in published[key]}
        differ = []
        for episode in episodes:
            old = reference[episode["seed"]]
            fields = [f for f in episode if f not in MEASURED and episode[f] != old.get(f)]
            if fields:
                differ.append((int(episode["seed"]), fields))
        same = len(episodes) - len(differ)
        print(f"{key}: {same} of {len(episodes)} episodes identical in every field but compute time")
        for seed, fields in differ:
            print(f"  seed {seed} differs in {', '.join(fields)}")


if __name__ == "__main__":
    main()
