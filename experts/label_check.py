"""Label equality: today's expert against labels recorded from a reference solver.

    python -m experts.label_check record PATH.npz [--scenes 100]
    python -m experts.label_check compare PATH.npz [--states N]

A faster solve must still label the same optimization problem. On a fixed set of recorded
states, its best trajectory's cost is within :data:`COST_TOLERANCE` (1 %) of the recorded one or
lower in at least :data:`REQUIRED_SHARE` (95 %) of the states, and its status is never worse
(optimal, then feasible, then the failures). ``record`` labels seeded scenes of the exchanges of
:data:`experts.bench.ENVS` with each of :data:`PLANNERS` and keeps the observations, the costs and
the statuses; ``compare`` labels the same observations with today's code and prints, per case,
the share within tolerance and the states whose status got worse. Exits 1 when a case misses.
Runs on one core (BLAS threads pinned). ``tests/experts/test_label_check.py`` runs the comparison
on a small recorded set.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import sys  # noqa: E402
from dataclasses import dataclass  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from tqdm import tqdm  # noqa: E402

from experts.bench import ENVS, make_scenes  # noqa: E402
from experts.config import ExpertConfig  # noqa: E402
from experts.expert import Expert, Label  # noqa: E402
from primer_env.observation import OBS_KEYS  # noqa: E402

#: The labelers compared: (variant, trajectories).
PLANNERS = (("parm_star", 1), ("parm", 1))
#: A cost this much above the recorded one (relative) still counts as the same optimum.
COST_TOLERANCE = 0.01
#: The share of states that must be within tolerance.
REQUIRED_SHARE = 0.95
#: Statuses from best to worst; the failures rank alike.
STATUS_RANK = {"optimal": 0, "feasible": 1, "infeasible": 2, "timeout": 2, "error": 2}
#: Time budgets far above any solve here (s): the check compares optima, which a slow or busy
#: machine must not turn into timeouts; IPOPT's iteration budget stays the default.
DEADLINE, CPU_TIME = 60.0, 30.0


def expert_for(variant: str, trajs: int) -> Expert:
    """The labeler of a case, with the check's time budgets."""
    return Expert(ExpertConfig(variant=variant, num_trajs=trajs, deadline=DEADLINE, max_cpu_time=CPU_TIME))


@dataclass(frozen=True)
class CaseResult:
    """One (env, planner) case of a comparison."""

    case: str
    states: int
    within: int  #: states within the cost tolerance (or better), status not worse
    worse_status: tuple[int, ...]  #: the states whose status got worse
    max_excess: float  #: the largest relative cost excess over the recorded cost (0 if none)

    @property
    def share(self) -> float:
        return self.within / self.states if self.states else 1.0

    @property
    def ok(self) -> bool:
        return self.share >= REQUIRED_SHARE and not self.worse_status


def case_name(env: str, variant: str, trajs: int) -> str:
    return f"{env} | {variant} x{trajs}"


def _label_all(expert: Expert, observations: list[dict], desc: str) -> list[Label]:
    expert.solve(observations[0])  # builds the NLP of this shape outside the labels' deadlines
    return [expert.solve(obs) for obs in tqdm(observations, desc=desc, leave=False)]


def record(path: str | Path, scenes: int) -> None:
    """Label ``scenes`` seeded scenes per env with each planner and save them at ``path``."""
    arrays: dict[str, np.ndarray] = {}
    cases = []
    for env, num_drones in ENVS.items():
        observations = make_scenes(num_drones, scenes)
        for variant, trajs in PLANNERS:
            name = case_name(env, variant, trajs)
            labels = _label_all(expert_for(variant, trajs), observations, name)
            c = len(cases)
            cases.append(name)
            for key in OBS_KEYS:
                arrays[f"{c}/{key}"] = np.stack([obs[key] for obs in observations])
            arrays[f"{c}/cost"] = np.array([lab.costs[0] if lab.ok else np.nan for lab in labels])
            arrays[f"{c}/status"] = np.array([lab.status for lab in labels])
            arrays[f"{c}/config"] = np.array([variant, str(trajs)])
    arrays["cases"] = np.array(cases)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **arrays)


def compare(path: str | Path, states: int | None = None) -> list[CaseResult]:
    """Label the recorded states of ``path`` (the first ``states`` of each case) with today's
    code and compare them with the recorded labels."""
    with np.load(path) as npz:  # each entry read once (an NpzFile decompresses on every access)
        data = {key: npz[key] for key in npz.files}
    results = []
    for c, name in enumerate(data["cases"].tolist()):
        variant, trajs = data[f"{c}/config"].tolist()
        costs, statuses = data[f"{c}/cost"], data[f"{c}/status"].tolist()
        count = len(costs) if states is None else min(states, len(costs))
        observations = [{key: data[f"{c}/{key}"][s] for key in OBS_KEYS} for s in range(count)]
        labels = _label_all(expert_for(variant, int(trajs)), observations, name)
        within, worse, excess = 0, [], 0.0
        for s, lab in enumerate(labels):
            ref_cost, ref_status = float(costs[s]), statuses[s]
            if STATUS_RANK[lab.status] > STATUS_RANK[ref_status]:
                worse.append(s)
                continue
            if not np.isfinite(ref_cost):  # the reference found nothing: anything is as good
                within += 1
                continue
            over = (float(lab.costs[0]) - ref_cost) / max(abs(ref_cost), 1e-9)
            excess = max(excess, over)
            within += over <= COST_TOLERANCE
        results.append(CaseResult(name, count, within, tuple(worse), excess))
    return results


def format_results(results: list[CaseResult]) -> str:
    lines = [
        f"| case | states | within {100 * COST_TOLERANCE:g} % or better | worse status | largest excess |",
        "|---|---|---|---|---|",
    ]
    for r in results:
        worse = ", ".join(map(str, r.worse_status)) or "none"
        share = f"{r.within} ({100 * r.share:.0f} %)"
        lines.append(f"| {r.case} | {r.states} | {share} | {worse} | {100 * r.max_excess:+.2f} % |")
    verdict = "same labels" if all(r.ok for r in results) else "DIFFERENT labels"
    lines.append(f"\n{verdict} (needed: >= {100 * REQUIRED_SHARE:g} % within, no worse status)")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    rec = sub.add_parser("record", help="label seeded scenes with today's code and save them")
    rec.add_argument("path")
    rec.add_argument("--scenes", type=int, default=100, help="scenes per env (default 100)")
    cmp_ = sub.add_parser("compare", help="label recorded states with today's code and compare")
    cmp_.add_argument("path")
    cmp_.add_argument("--states", type=int, default=None, help="the first N states of each case")
    args = parser.parse_args(argv)
    if args.command == "record":
        if args.scenes < 1:
            parser.error(f"--scenes must be >= 1, got {args.scenes}")
        record(args.path, args.scenes)
        print(f"wrote {args.path}")
        return 0
    if not Path(args.path).is_file():
        parser.error(f"no recorded labels at {args.path} (make them with `record`)")
    if args.states is not None and args.states < 1:
        parser.error(f"--states must be >= 1, got {args.states}")
    results = compare(args.path, args.states)
    print(format_results(results))
    return 0 if all(r.ok for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
