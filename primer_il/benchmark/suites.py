"""The benchmark suites: what each one flies or times, and the rows of its table.

Every suite takes the validated :class:`~primer_il.benchmark.config.SuiteSettings`, the run's
:class:`~primer_il.benchmark.episodes.EpisodeLog` (so a killed run resumes where it stopped) and a
progress callback, and returns a :class:`SuiteResult`: the table rows, the per-episode records
and the raw samples the figures are drawn from.

Metric definitions: docs/environment.md#metrics (``env.metrics()``). Rates are given in percent. The
"obstacle failure" of an episode is any drone-obstacle collision; its "dynamic failure" is any
sample over the translational or yaw-rate limits. Compute times are the per-replan wall-clock
times the planners reported to the env (one thread); a cell's figure is their median.
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch

import primer_env
from primer_env.config import EnvConfig
from primer_env.core.metrics import STALE_TRACK_AGE
from primer_il.benchmark.config import PlannerSpec, SuiteSettings, env_kwargs, student_config
from primer_il.benchmark.episodes import EpisodeLog
from primer_il.benchmark.intervals import wilson_interval
from primer_il.compare import TERMS, paired
from primer_il.evaluation import decision_states, fly, mean_travel_time
from primer_il.planners import build_planner

Progress = Callable[[str], None]

SUCCESS_NOTE = (
    "success CI low / high: the 95 % Wilson score interval of the cell's success rate over its runs "
    "(with 20 runs, 19 successes give 76-99 %, 20 give 84-100 %). Collisions count colliding "
    'pair-samples (0.01 s); "of which stale track": drone-obstacle ones where the drone\'s track of '
    f"that obstacle was more than {STALE_TRACK_AGE} s old (primer_env.core.metrics.STALE_TRACK_AGE). "
    "Travel time is the mean over the runs in which every drone arrived, cost the mean over the "
    "successful runs (blank when there are none). Compute: the median of the cell's per-replan "
    "times (the figure beside the paper's, whose table does not say which statistic it gives), "
    "and their mean."
)

#: ``paper_single``'s paired-gap columns: seeds, mean difference, its standard error, percentage.
PAIRED_COLUMNS = ("paired_runs", "cost_vs_ref", "cost_vs_ref_se", "cost_vs_ref_pct")
#: Title of ``paper_single``'s table of the cost's terms and the paired gap (``ref``: the first planner).
COST_TABLE = "The cost, term by term, and paired against {ref}"
PAIRED_NOTE = (
    "The cost's terms (time, final position, FOV, yaw acceleration, with the expert's weights) are "
    "means over the successful runs, like the cost. The paired gap (cost vs ref) is each seed's cost "
    "minus {ref}'s on the seeds that both flew successfully: its mean, standard error and percentage "
    "of {ref}'s mean cost on those seeds (the target's figure). The final term is measured where the "
    "episode ends (primer_env.core.metrics), at the end of the 0.1 s step in which the drone came "
    "within the goal tolerance, so it varies by several points from seed to seed."
)


@dataclass
class SuiteResult:
    """A suite's table (``rows`` with ``columns``) and what the figures need; ``sample`` and
    ``seeds`` say what was flown or timed when it is not ``seeds`` episodes per cell (the speed
    suite's states)."""

    columns: list[str]
    rows: list[dict[str, Any]]
    episodes: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    samples: dict[str, dict[str, list[float]]] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    sample: str | None = None
    seeds: list[int] | None = None
    #: Further tables of ``results.md``, by title: their columns (of the rows; JSON and CSV hold
    #: every column, the main table only ``columns``).
    tables: dict[str, list[str]] = field(default_factory=dict)


def fly_cell(
    log: EpisodeLog, key: str, spec: PlannerSpec, s: SuiteSettings, env_fields: dict, progress: Progress
) -> list[dict[str, Any]]:
    """The episodes of one (environment, planner) cell, flying only those not in ``log``."""
    todo = [seed for seed in s.seeds if log.get(key, seed) is None]
    if todo:
        if spec.name == "primer":
            planner = build_planner(student_config(s), EnvConfig(**env_fields), num_trajs=spec.trajs)
        else:
            planner = build_planner(
                spec.name, EnvConfig(**env_fields), num_trajs=spec.trajs, solve_processes=s.expert_processes
            )

        statuses = getattr(planner, "solve_statuses", None)  # an expert's IPOPT runs by status

        def record(seed: int, metrics: dict[str, float], env: Any) -> None:
            times = env.unwrapped.swarm.metrics.compute_times
            extra = {}
            if statuses is not None:
                extra["solve_statuses"] = dict(statuses)
                statuses.clear()
            log.add(key, seed, {**metrics, "compute_times_ms": [1e3 * t for t in times], **extra})
            progress(f"{key} seed {seed}")

        torch.set_num_threads(1)
        fly(planner, env_fields, todo, on_episode=record)
    return [{"seed": seed, **log.get(key, seed)} for seed in s.seeds]


def _pct(episodes: list[dict], key: str) -> float:
    return 100.0 * float(np.mean([e[key] for e in episodes]))


def _cost(episodes: list[dict]) -> float:
    """Mean cost over the successful runs (NaN when none was): a collided run's cost is mostly its
    final-position term far from the goal, which says nothing about the trajectory's quality; the
    failures are counted in the success and failure columns instead."""
    won = [e["cost"] for e in episodes if e["success"]]
    return float(np.mean(won)) if won else float("nan")


def _cost_terms(episodes: list[dict], reference: list[dict]) -> dict[str, float]:
    """The cost's terms (means over the successful runs, as the cost column) and the paired cost
    difference from ``reference``'s episodes on the seeds both flew successfully: its mean, standard
    error and percentage of the reference's mean there (NaN for the reference itself, or with no
    such seed)."""
    won = [e for e in episodes if e["success"]]
    out = {t: float(np.mean([e[t] for e in won])) if won else float("nan") for t in TERMS}
    if episodes is reference:
        return {**out, **dict.fromkeys(PAIRED_COLUMNS, float("nan"))}
    try:
        p = paired({int(e["seed"]): e for e in reference}, {int(e["seed"]): e for e in episodes}, True)
    except ValueError:  # no seed that both flew successfully
        return {**out, **dict.fromkeys(PAIRED_COLUMNS, float("nan"))}
    return {**out, **dict(zip(PAIRED_COLUMNS, (p.n, p.mean, p.stderr, p.percent), strict=True))}


def _success(episodes: list[dict]) -> dict[str, float]:
    """The success rate and its 95 % Wilson interval, in percent (columns ``success``,
    ``success_lo``, ``success_hi``)."""
    wins = sum(bool(e["success"]) for e in episodes)
    low, high = wilson_interval(wins, len(episodes))
    return {"success": 100.0 * wins / len(episodes), "success_lo": 100.0 * low, "success_hi": 100.0 * high}


def _notes(episodes: dict[str, list[dict]]) -> list[str]:
    """The notes of a flying suite: how to read the success interval, the failed episodes, and
    how the experts' solves ended."""
    return [SUCCESS_NOTE, *_failure_notes(episodes), *_solve_notes(episodes)]


def _failure_notes(episodes: dict[str, list[dict]], most: int = 5) -> list[str]:
    """One note per cell with failed episodes: their seeds (up to ``most``) and what ended them."""
    notes = []
    for key, eps in episodes.items():
        failed = [e for e in eps if not e["success"]]
        if not failed:
            continue
        shown = ", ".join(f"{int(e['seed'])} ({_failure_cause(e)})" for e in failed[:most])
        more = f" and {len(failed) - most} more" if len(failed) > most else ""
        notes.append(f"{key}: {len(failed)} of {len(eps)} failed: {shown}{more}.")
    return notes


def _solve_notes(episodes: dict[str, list[dict]]) -> list[str]:
    """One note per expert cell: its IPOPT runs counted by status (cells flown before the count
    existed, and the student's, get none), then what the counts mean."""
    notes = []
    for key, eps in episodes.items():
        if not eps or any("solve_statuses" not in e for e in eps):
            continue
        total: Counter[str] = Counter()
        for e in eps:
            total.update(e["solve_statuses"])
        counts = ", ".join(f"{n} {status}" for status, n in total.most_common())
        notes.append(
            f"{key}: {sum(total.values())} IPOPT runs (one per initial guess of each solve): {counts}."
        )
    if notes:
        notes.append(
            "An IPOPT run ends at the expert's budget (max_cpu_time, max_iter: configs/expert/) as "
            "timeout or, not converged, as feasible or infeasible: a slower or busier machine "
            "stops more runs there. Apart from that budget the expert is deterministic on one "
            "machine, but its flights differ between machines (IPOPT's linear algebra need not "
            "round alike on another CPU, and the closed loop amplifies any difference): the "
            "expert rows are this machine's."
        )
    return notes


def _failure_cause(episode: dict) -> str:
    causes = []
    if episode["collisions_drone_obstacle"] > 0:
        stale = episode.get("collisions_stale_track", 0.0)  # absent in runs flown before it existed
        causes.append("drone-obstacle collision" + (", stale track" if stale > 0 else ""))
    if episode["collisions_drone_drone"] > 0:
        causes.append("drone-drone collision")
    return " and ".join(causes) or "not arrived in time"


def _collisions(episodes: list[dict]) -> dict[str, float]:
    """A cell's colliding pair-samples: drone-drone, drone-obstacle, and of those the stale-track
    ones (NaN, shown "-", for episodes flown before that metric existed)."""
    return {
        "collisions_dd": float(np.sum([e["collisions_drone_drone"] for e in episodes])),
        "collisions_do": float(np.sum([e["collisions_drone_obstacle"] for e in episodes])),
        "collisions_stale": float(np.sum([e.get("collisions_stale_track", np.nan) for e in episodes])),
    }


def _compute_ms(episodes: list[dict]) -> dict[str, float]:
    """The median and the mean of a cell's per-replan compute times, in ms."""
    times = [t for e in episodes for t in e["compute_times_ms"]]
    if not times:
        return {"compute_ms": 0.0, "compute_mean_ms": 0.0}
    return {"compute_ms": float(np.median(times)), "compute_mean_ms": float(np.mean(times))}


def _flown(
    s: SuiteSettings, log: EpisodeLog, progress: Progress, cells: list[tuple[str, dict, PlannerSpec]]
) -> dict[str, list[dict]]:
    """The episodes of every ``(label, env fields, planner)`` cell, keyed ``"label | planner xK"``."""
    result: dict[str, list[dict]] = {}
    for label, env_fields, spec in cells:
        key = f"{label} | {spec.label} x{spec.trajs}"
        result[key] = fly_cell(log, key, spec, s, env_kwargs(s.env, **env_fields), progress)
    return result


def _samples(episodes: dict[str, list[dict]]) -> dict[str, dict[str, list[float]]]:
    return {
        key: {
            "compute_ms": [t for e in eps for t in e["compute_times_ms"]],
            "travel_time": [e["travel_time"] for e in eps if e["all_arrived"]],  # as in the table
            "acc_integral": [e["acc_integral"] for e in eps],
            "jerk_integral": [e["jerk_integral"] for e in eps],
        }
        for key, eps in episodes.items()
    }


def paper_single(s: SuiteSettings, log: EpisodeLog, progress: Progress) -> SuiteResult:
    """PRIMER vs PARM* on the single-trefoil scenario."""
    cells = [("single trefoil", {}, spec) for spec in s.planners]
    episodes = _flown(s, log, progress, cells)
    reference = next(iter(episodes.values()))  # the first planner's: the paired gap's reference
    rows = []
    for (_, _, spec), eps in zip(cells, episodes.values(), strict=True):
        rows.append({
            "planner": spec.label, "trajs": spec.trajs, "runs": len(eps),
            "cost": _cost(eps),
            **_compute_ms(eps),
            **_success(eps),
            "obst_failure": 100.0 * float(np.mean([e["collisions_drone_obstacle"] > 0 for e in eps])),
            "dyn_failure": 100.0 * float(np.mean(
                [e["transl_violation_rate"] > 0 or e["yaw_violation_rate"] > 0 for e in eps]
            )),
            "travel_time": mean_travel_time(eps),
            **_cost_terms(eps, reference),
        })  # fmt: skip
    columns = ["planner", "trajs", "runs", "cost", "compute_ms", "compute_mean_ms", "success", "success_lo",
               "success_hi", "obst_failure", "dyn_failure", "travel_time"]  # fmt: skip
    terms = ["planner", "trajs", *TERMS, *PAIRED_COLUMNS]
    ref = rows[0]["planner"]
    notes = [*_notes(episodes), PAIRED_NOTE.format(ref=ref)]
    tables = {COST_TABLE.format(ref=ref): terms}
    return SuiteResult(columns + terms[2:], rows, episodes, _samples(episodes), notes, tables=tables)


def paper_multi(s: SuiteSettings, log: EpisodeLog, progress: Progress) -> SuiteResult:
    """The position exchange with every planner of the paper's table, in each environment."""
    cells = [(c["label"], {k: v for k, v in c.items() if k != "label"}, spec)
             for c in s.cells for spec in s.planners]  # fmt: skip
    episodes = _flown(s, log, progress, cells)
    rows = []
    for (label, _, spec), eps in zip(cells, episodes.values(), strict=True):
        rows.append({
            "env": label, "planner": spec.label, "trajs": spec.trajs, "runs": len(eps),
            **_compute_ms(eps),
            **_success(eps),
            "travel_time": mean_travel_time(eps),
            "fov_rate": _pct(eps, "fov_rate"),
            "max_cont_fov_frames": float(np.mean([e["max_cont_fov_frames"] for e in eps])),
            "transl_viol": _pct(eps, "transl_violation_rate"),
            "yaw_viol": _pct(eps, "yaw_violation_rate"),
            **_collisions(eps),
        })  # fmt: skip
    columns = ["env", "planner", "trajs", "runs", "compute_ms", "compute_mean_ms", "success", "success_lo",
               "success_hi", "travel_time", "fov_rate", "max_cont_fov_frames", "transl_viol", "yaw_viol",
               "collisions_dd", "collisions_do", "collisions_stale"]  # fmt: skip
    return SuiteResult(columns, rows, episodes, _samples(episodes), _notes(episodes))


def speed(s: SuiteSettings, log: EpisodeLog, progress: Progress) -> SuiteResult:
    """Expert and student compute on the same observations, then the student's full replanning
    step (network share + selection + deconfliction check) per drone in swarms of growing size.

    The planners take turns on each observation (the student, then each expert), so a drift of
    the machine's speed during the run (tens of percent over minutes on a shared VM) slows them
    alike and the ratio holds; timed one after the other, a drift between the phases moved it.
    The student is run once untimed before it is timed on each observation (see below)."""
    torch.set_num_threads(1)
    env = EnvConfig(**env_kwargs(s.env))
    student = build_planner(student_config(s), env)
    # Decision states of PRIMER-flown episodes of the suite's scenario.
    state_seeds: list[int] = []
    observations = decision_states(env_kwargs(s.env), s.observations, s.seed, student, state_seeds)
    student.warm_up({str(i): o for i, o in enumerate(observations[:3])})
    experts = {trajs: build_planner("parm_star", env, num_trajs=trajs).expert for trajs in s.expert_trajs}
    for expert in experts.values():
        expert.solve(observations[0])  # builds the NLPs (once per problem shape)
    student_ms: list[float] = []
    expert_ms: dict[int, list[float]] = {trajs: [] for trajs in experts}
    for i, obs in enumerate(observations):
        # An untimed run first: the expert's solve before it evicts the network's weights from the
        # caches, where on board (the student alone) they stay; timed cold, PRIMER took 1.1 ms
        # against 0.6-0.7 ms.
        student.choose(obs, student.propose([obs])[0])
        t0 = time.perf_counter()
        student.choose(obs, student.propose([obs])[0])
        student_ms.append(1e3 * (time.perf_counter() - t0))
        for trajs, expert in experts.items():
            expert_ms[trajs].append(1e3 * expert.solve(obs).solve_time)
        progress(f"observation {i + 1}/{len(observations)}")
    nan = float("nan")  # a column that does not apply to the row
    mirrored = " + 6 mirrored" if student.network.mirror else ""
    companions = len(student.networks) - 1
    if companions:  # each companion proposes as many again
        mirrored += f", and {companions} companion{'s' if companions > 1 else ''}'s as many"
    rows = [{"what": f"PRIMER (K = 6{mirrored}, {s.precision}), network + selection", "drones": 1,
             "median_ms": float(np.median(student_ms)), "ratio": 1.0,
             "network_selection_ms": float(np.median(student_ms)), "check_ms": nan}]  # fmt: skip
    for trajs, times in expert_ms.items():
        med = float(np.median(times))
        what = f"PARM* ({trajs} trajector{'y' if trajs == 1 else 'ies'})"
        rows.append({"what": what, "drones": 1, "median_ms": med,
                     "ratio": med / rows[0]["median_ms"], "network_selection_ms": nan,
                     "check_ms": nan})  # fmt: skip
    for n in s.batch_drones:
        rows.append({"what": "PRIMER full step per drone (network + selection + check)", "drones": n,
                     "ratio": nan, **_swarm_step_times(s, n)})  # fmt: skip
        progress(f"swarm of {n}")
    columns = ["what", "drones", "median_ms", "ratio", "network_selection_ms", "check_ms"]
    seeds = f"{state_seeds[0]}..{state_seeds[-1]}" if len(state_seeds) > 1 else str(state_seeds[0])
    sample = (
        f"{len(observations)} decision states of PRIMER's flights of seeds {seeds} (the suite's env), "
        f"each timed for every planner in turn; the full step over one {s.swarm_time:g} s exchange of "
        f"seed {s.seed} per swarm size"
    )
    return SuiteResult(columns, rows, sample=sample, seeds=sorted({*state_seeds, s.seed}))


def _radius(s: SuiteSettings, n: int) -> float:
    """The exchange circle for ``n`` drones: the suite's radius, grown so the starts stay apart."""
    return max(s.env.get("radius", 3.0), s.radius_per_drone * n)


def _swarm_step_times(s: SuiteSettings, n: int) -> dict[str, float]:
    """A drone's replanning steps over ``swarm_time`` seconds of an exchange of ``n``, in ms:
    ``median_ms`` the median of the steps' totals (its share of the batched network, its
    selection, and the check and delay check of the plan it submitted, if any),
    ``network_selection_ms`` the median of the first two, ``check_ms`` the mean check time per
    submitted plan. A collision does not end the episode here: it would cut the timing short to
    the crowded first seconds (the 8-drone exchange of seed 3,000,000,000 hits an obstacle at
    3.3 s), and the figure would depend on when it happened."""
    fields = {**s.env, "scenario": "position_exchange", "num_drones": n, "num_obstacles": 2,
              "radius": _radius(s, n), "max_time": s.swarm_time,
              "terminate_on_collision": False}  # fmt: skip
    env = primer_env.parallel_env(**env_kwargs(fields))
    planner = build_planner(student_config(s), env.unwrapped.config)
    obs, infos = env.reset(seed=s.seed)
    planner.warm_up(obs)
    decon = env.unwrapped.swarm.decon
    index = {agent: i for i, agent in enumerate(env.possible_agents)}
    # A step's check happens after its decision (availability, then the delay check), and ends
    # before the drone's next decision: the check seconds a drone spends between two decisions
    # are those of the first one's plan.
    planned, totals = [], []
    open_steps: dict[str, tuple[float, float]] = {}  # drone -> (planner s, its check s at the decision)

    def close(agent: str) -> None:
        if agent in open_steps:
            seconds, check_before = open_steps.pop(agent)
            totals.append(seconds + decon.check_seconds[index[agent]] - check_before)

    while env.agents:
        due = [a for a in env.agents if infos[a]["decision_due"]]
        actions = planner.actions(env, obs, infos)
        for agent in due:  # a kept plan costs its planner time too
            close(agent)
            planned.append(planner.last_compute_time[agent])
            open_steps[agent] = (planned[-1], float(decon.check_seconds[index[agent]]))
        obs, _, _, _, infos = env.step(actions)
    for agent in list(open_steps):
        close(agent)
    check = float(decon.check_seconds.sum()) / max(1, int(decon.submitted.sum()))
    return {"median_ms": 1e3 * float(np.median(totals)),
            "network_selection_ms": 1e3 * float(np.median(planned)), "check_ms": 1e3 * check}  # fmt: skip


def scale(s: SuiteSettings, log: EpisodeLog, progress: Progress) -> SuiteResult:
    """PRIMER (and PARM* for small swarms) over a grid of swarm sizes and obstacle counts."""
    rows, episodes = [], {}
    specs = [PlannerSpec("primer", 6)] + ([PlannerSpec("parm_star", 1)] if s.expert_max_drones else [])
    for n in s.drones:
        for m in s.obstacles:
            fields = env_kwargs(s.env, num_drones=n, num_obstacles=m, radius=_radius(s, n))
            for spec in specs:
                if spec.name != "primer" and n > s.expert_max_drones:
                    continue
                key = f"{n} drones, {m} obstacles | {spec.label} x{spec.trajs}"
                eps = fly_cell(log, key, spec, s, fields, progress)
                episodes[key] = eps
                rows.append({
                    "planner": spec.label, "drones": n, "obstacles": m, "runs": len(eps),
                    **{f"{k}_per_drone": v for k, v in _compute_ms(eps).items()},
                    **_success(eps),
                    "travel_time": mean_travel_time(eps),
                    "cost": _cost(eps),
                    **_collisions(eps),
                })  # fmt: skip
    columns = ["planner", "drones", "obstacles", "runs", "compute_ms_per_drone", "compute_mean_ms_per_drone",
               "success", "success_lo", "success_hi", "travel_time", "cost", "collisions_dd", "collisions_do",
               "collisions_stale"]  # fmt: skip
    return SuiteResult(columns, rows, episodes, _samples(episodes), _notes(episodes))


SUITES: dict[str, Callable[[SuiteSettings, EpisodeLog, Progress], SuiteResult]] = {
    "paper_single": paper_single,
    "paper_multi": paper_multi,
    "speed": speed,
    "scale": scale,
}
