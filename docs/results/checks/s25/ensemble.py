"""Exploratory: two trained students proposing together, one selection picking (rule.txt, E).

    python docs/results/checks/s25/ensemble.py CELL FIRST LAST OUT.json SECOND_CHECKPOINT

The shipped planner, with the candidates of a second policy (its forward, mirror included, on
the same observation) appended to the shipped policy's before the selection: 24 candidates
instead of 12. The drone's compute time counts both forwards. CELL and the output as in
``docs/results/checks/s24/student_ab.py``.
"""

import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "s24"))
from watch import env_kwargs, fly_watched, summary  # s24's flights and envs

from primer_il.checkpoint import load_policy
from primer_il.evaluate import build_planner
from primer_il.inference import DEFAULT_PRECISION, InferencePolicy
from primer_il.planner import MIRROR


class _Ensemble:
    """``planner`` whose ``propose`` also asks ``second``; the rest is the planner's own."""

    def __init__(self, planner, second: InferencePolicy) -> None:
        self.planner = planner
        self.second = second
        planner.propose = self.propose  # actions() and warm_up() call it through the instance

    def propose(self, observations: list[dict]) -> np.ndarray:
        return np.concatenate([self.planner.network(observations), self.second(observations)], axis=1)


cell, first, last, out, second_path = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), *sys.argv[4:6]
planner = build_planner("primer", companions=[], clearance=0.0)
_Ensemble(planner, InferencePolicy(load_policy(second_path), DEFAULT_PRECISION, MIRROR))
res = fly_watched(planner, env_kwargs(cell), range(first, last))
with open(out, "w") as f:
    json.dump(res, f)
print(summary(f"{cell} {first}..{last - 1} shipped + {second_path}", res), flush=True)
