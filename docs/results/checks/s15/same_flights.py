"""Episode by episode, are two benchmark runs' flights the same?

    python docs/results/checks/s15/same_flights.py OLD/results.json NEW/results.json

For every cell of NEW that OLD also holds, counts the episodes (matched by seed) whose flight
metrics agree to 1e-9 relative. Not exact equality: the cost integrals' last bits follow the
machine's floating-point summation, about 1e-12 here, while a changed flight moves them by far more.
"""

from __future__ import annotations

import json
import sys

KEYS = (
    "success", "travel_time", "cost", "fov_rate", "max_cont_fov_frames", "collisions_drone_obstacle",
    "collisions_drone_drone", "transl_violation_rate", "yaw_violation_rate",
)  # fmt: skip


def close(a: float, b: float, rel: float = 1e-9) -> bool:
    return abs(a - b) <= rel * max(1.0, abs(a), abs(b))


def main(old_path: str, new_path: str) -> None:
    with open(old_path) as f:
        old = json.load(f)["episodes"]
    with open(new_path) as f:
        new = json.load(f)["episodes"]
    for cell, episodes in new.items():
        if cell not in old:
            print(f"{cell}: not in {old_path}")
            continue
        by_seed = {int(e["seed"]): e for e in old[cell]}
        same = sum(
            int(e["seed"]) in by_seed and all(close(by_seed[int(e["seed"])][k], e[k]) for k in KEYS)
            for e in episodes
        )
        print(f"{cell}: {same} of {len(episodes)} episodes fly alike")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
