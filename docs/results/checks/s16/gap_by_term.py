"""Where the single-trefoil cost gap lies, term by term, with its standard error.

    python docs/results/checks/s16/gap_by_term.py docs/results/paper_single/results.json [...]

For each `paper_single` results file: PRIMER's cost minus PARM*'s, paired per seed, for the
total and for each weighted term, as mean +- standard error over the seeds both flew. The
``final`` term (100 |p - G|^2 where the episode ends, i.e. at the end of the 0.1 s step in which
the drone came within 0.5 m of its goal) lies between 0 and 25 whatever the planner; its spread
across seeds is printed too, since it decides how much of the total gap 20 seeds can resolve.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

TERMS = ("cost", "cost_final", "cost_time", "cost_fov", "cost_yaw")


def _cells(path: str) -> tuple[list[dict], list[dict]]:
    episodes = json.loads(Path(path).read_text())["episodes"]
    (parm,) = [v for k, v in episodes.items() if "PARM*" in k]
    (primer,) = [v for k, v in episodes.items() if "PRIMER" in k]
    return parm, primer


def report(path: str) -> None:
    parm, primer = _cells(path)
    by_seed = {e["seed"]: e for e in parm}
    pairs = [(by_seed[e["seed"]], e) for e in primer if e["seed"] in by_seed]
    print(f"{path}: {len(pairs)} seeds")
    ref = np.mean([a["cost"] for a, _ in pairs])
    for term in TERMS:
        a = np.array([p[term] for p, _ in pairs])
        b = np.array([q[term] for _, q in pairs])
        d = b - a
        se = d.std(ddof=1) / np.sqrt(len(d))
        print(
            f"  {term:11s} PARM* {a.mean():6.2f} (sd {a.std(ddof=1):4.1f})  PRIMER {b.mean():6.2f} "
            f"(sd {b.std(ddof=1):4.1f})  gap {d.mean():+5.2f} +- {se:4.2f} "
            f"({100 * d.mean() / ref:+5.1f} % of PARM*'s cost)"
        )


if __name__ == "__main__":
    for arg in sys.argv[1:]:
        report(arg)
