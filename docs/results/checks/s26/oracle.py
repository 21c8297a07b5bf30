"""Diagnostic: the shipped planner with PARM*'s own solution among its candidates.

    python docs/results/checks/s26/oracle.py FIRST LAST OUT.json

On the single trefoil (fixed latency 0.15 s, so the expert's solve time does not reach the
flight), every decision the selection gets the network's 12 candidates and the label PARM*
solves for the same observation (when a solve succeeds), and picks among them as always. If the
flights then cost what PARM*'s own cost, the gap to PARM* is in the network's candidates; if
not, some of it is in the selection and its repairs.
"""

import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "s24"))
from watch import env_kwargs, fly_watched, summary  # s24's flights and envs

from experts.expert import Expert
from primer_il.evaluate import build_planner, expert_config


class _WithExpert:
    def __init__(self, planner, expert: Expert) -> None:
        self.planner, self.expert = planner, expert
        planner.propose = self.propose  # actions() and warm_up() call it through the instance

    def propose(self, observations: list[dict]) -> np.ndarray:
        cands = self.planner.network(observations)
        out = []
        for o, c in zip(observations, cands, strict=True):
            label = self.expert.solve(o)
            extra = label.actions[:1] if label.ok else c[:1]  # the same count either way
            out.append(np.concatenate([c, extra]))
        return np.stack(out)


if __name__ == "__main__":
    first, last, out = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
    planner = build_planner("primer", companions=[], clearance=0.0)
    _WithExpert(planner, Expert(expert_config("parm_star")))
    res = fly_watched(planner, env_kwargs("single"), range(first, last))
    with open(out, "w") as f:
        json.dump(res, f)
    print(summary(f"single {first}..{last - 1} shipped + PARM*'s label", res), flush=True)
