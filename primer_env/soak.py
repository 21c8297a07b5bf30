"""Long-run robustness check: many short random-action episodes, every output checked, RSS tracked.

    python -m primer_env.soak [--episodes 10000] [--seed 0] [--every 500] [--out PATH.json]
                              [--max-time 6.0] [--warmup 6] [--no-progress] [--plot PATH.png]

Episode ``s`` (seeds ``--seed .. --seed + episodes - 1``) draws its settings from ``s`` alone: the
scenario and perception mode cycle with the seed (``position_exchange``, ``random``,
``single_trefoil`` x ``tracking``, ``oracle``), the rest is drawn (1-6 drones, 0-6 obstacles,
fixed or measured latency, sharing, collision termination, spare observation slots, the
localization error's size, who gets actions). Deconfliction and localization error are always on.
Actions are uniform in the action space. Every observation must be finite and in the observation
space, every info numeric with the :data:`~primer_env.env.INFO_KEYS`, every reward and end-of-episode
metric finite. NumPy ``RuntimeWarning``\\ s count as exceptions (the test suite treats them as
errors too). An exception is recorded (type, message, seed, settings, traceback) and the soak goes
on with the next episode.

The process RSS is sampled (after ``gc.collect()``) once the warm-up episodes have loaded imports
and caches, every ``--every`` episodes, and at the end; the summary gives the least-squares slope
of RSS over episodes. Exits 1 if anything failed. Replay one episode with
``--episodes 1 --seed S --warmup 0``. A robustness check, not a test; run it on one core.
"""

from __future__ import annotations

import os

# One core: BLAS threads must be pinned before numpy loads.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import gc  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import traceback  # noqa: E402
import warnings  # noqa: E402
from collections import Counter  # noqa: E402
from dataclasses import dataclass, field  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any  # noqa: E402

import numpy as np  # noqa: E402
from gymnasium import spaces  # noqa: E402

SCENARIO_CYCLE = ("position_exchange", "random", "single_trefoil")
PERCEPTION_CYCLE = ("tracking", "oracle")
ACTION_MODES = ("due", "all", "subset")
#: Warm-up episodes use seeds far from any soak range, so they never replay a measured episode.
WARMUP_SEED = 10**9
#: Enough warm-up episodes to visit every scenario x perception pair once.
DEFAULT_WARMUP = len(SCENARIO_CYCLE) * len(PERCEPTION_CYCLE)
#: Chosen from a measured ~460 steps/s over the settings mix, checks included (one core of a shared
#: 2-core machine): about 60 steps per episode keeps 10,000 episodes near 25 minutes.
DEFAULT_MAX_TIME = 6.0
#: Failure records kept in the summary (all failures are counted).
MAX_RECORDS = 50

SUMMARY_KEYS = (
    "ok", "episodes", "warmup_episodes", "warmup_failures", "warmup_records", "seeds", "max_time", "steps",
    "wall_time_s", "steps_per_s", "episodes_per_s", "exceptions", "exception_kinds", "exception_records",
    "observations_checked", "nonfinite_obs", "out_of_space_obs", "bad_infos", "nonfinite_rewards",
    "nonfinite_metrics", "problem_records", "rss_source", "rss_start_mb", "rss_end_mb", "rss_max_mb",
    "rss_peak_mb", "rss_slope_mb_per_1000_episodes", "rss_checkpoints", "coverage", "python", "platform",
)  # fmt: skip


def settings_for(seed: int) -> dict[str, Any]:
    """Environment keyword arguments and the action mode of soak episode ``seed`` (deterministic)."""
    rng = np.random.default_rng([seed, 1])
    scenario = SCENARIO_CYCLE[seed % len(SCENARIO_CYCLE)]
    perception = PERCEPTION_CYCLE[(seed // len(SCENARIO_CYCLE)) % len(PERCEPTION_CYCLE)]
    if scenario == "single_trefoil":
        drones, obstacles = 1, 1  # the scenario accepts nothing else
    else:
        drones, obstacles = int(rng.integers(1, 7)), int(rng.integers(0, 7))
    kwargs: dict[str, Any] = {
        "scenario": scenario,
        "num_drones": drones,
        "num_obstacles": obstacles,
        "perception": perception,
        "deconfliction": True,
        "loc_error_sigma": float(rng.uniform(0.005, 0.05)),
        "loc_error_bound": float(rng.uniform(0.02, 0.1)),
        "delta_max": float(rng.uniform(0.01, 0.1)),
        "latency_mode": "measured" if rng.random() < 0.25 else "fixed",
        "share_obstacles": bool(rng.random() < 0.8),
        "terminate_on_collision": bool(rng.random() < 0.5),
        "backoff_steps": int(rng.integers(0, 4)),
        "track_growth": 0.5 if rng.random() < 0.25 else 0.0,
    }
    if rng.random() < 0.25:  # spare slots exercise the padding
        kwargs["max_obstacles"] = max(4, obstacles) + int(rng.integers(1, 3))
        kwargs["max_agents"] = max(4, drones - 1) + int(rng.integers(1, 3))
    return {"env": kwargs, "actions": ACTION_MODES[int(rng.integers(len(ACTION_MODES)))]}


@dataclass
class Tally:
    """Counts of everything checked and everything that failed."""

    episodes: int = 0
    steps: int = 0
    observations_checked: int = 0
    exceptions: int = 0
    nonfinite_obs: int = 0
    out_of_space_obs: int = 0
    bad_infos: int = 0
    nonfinite_rewards: int = 0
    nonfinite_metrics: int = 0
    exception_kinds: Counter = field(default_factory=Counter)
    exception_records: list[dict[str, Any]] = field(default_factory=list)
    problem_records: list[dict[str, Any]] = field(default_factory=list)
    coverage: dict[str, Counter] = field(default_factory=dict)

    @property
    def failures(self) -> int:
        return (
            self.exceptions
            + self.nonfinite_obs
            + self.out_of_space_obs
            + self.bad_infos
            + self.nonfinite_rewards
            + self.nonfinite_metrics
        )

    def problem(self, kind: str, seed: int, step: int, detail: str) -> None:
        if len(self.problem_records) < MAX_RECORDS:
            self.problem_records.append({"kind": kind, "seed": seed, "step": step, "detail": detail})

    def cover(self, settings: dict[str, Any]) -> None:
        env = settings["env"]
        for name, val in (
            ("scenario", env["scenario"]),
            ("num_drones", env["num_drones"]),
            ("num_obstacles", env["num_obstacles"]),
            ("perception", env["perception"]),
            ("latency_mode", env["latency_mode"]),
            ("actions", settings["actions"]),
        ):
            self.coverage.setdefault(name, Counter())[str(val)] += 1


def check_observations(
    obs: dict[str, Any], agents: list[str], space: spaces.Dict, tally: Tally, seed: int, step: int
) -> None:
    """Count observations with non-finite entries, and finite ones outside ``space``."""
    if sorted(obs) != sorted(agents):
        tally.out_of_space_obs += 1
        tally.problem("obs_agents", seed, step, f"observation keys {sorted(obs)} != agents {sorted(agents)}")
    for agent, o in obs.items():
        tally.observations_checked += 1
        finite = isinstance(o, dict) and all(np.all(np.isfinite(np.asarray(v, float))) for v in o.values())
        if not finite:
            tally.nonfinite_obs += 1
            bad = [k for k, v in o.items() if not np.all(np.isfinite(np.asarray(v, float)))]
            tally.problem("nonfinite_obs", seed, step, f"{agent}: non-finite entries in {bad}")
        elif not space.contains(o):
            tally.out_of_space_obs += 1
            tally.problem("out_of_space_obs", seed, step, f"{agent}: {_why_outside(o, space)}")


def _why_outside(o: dict[str, Any], space: spaces.Dict) -> str:
    if set(o) != set(space.spaces):
        return f"keys {sorted(o)} != {sorted(space.spaces)}"
    for key, sub in space.spaces.items():
        arr = np.asarray(o[key])
        if not sub.contains(arr):
            return f"{key}: shape {arr.shape} dtype {arr.dtype} range [{arr.min():.4g}, {arr.max():.4g}]"
    return "unknown"


def check_infos(infos: dict[str, Any], agents: list[str], tally: Tally, seed: int, step: int) -> None:
    """Count infos whose keys differ from :data:`INFO_KEYS` or whose values are not finite numbers."""
    from primer_env.env import INFO_KEYS

    if sorted(infos) != sorted(agents):
        tally.bad_infos += 1
        tally.problem("info_agents", seed, step, f"info keys {sorted(infos)} != agents {sorted(agents)}")
    for agent, info in infos.items():
        if not isinstance(info, dict) or set(info) != set(INFO_KEYS):
            tally.bad_infos += 1
            tally.problem("info_keys", seed, step, f"{agent}: keys {sorted(info)}")
            continue
        bad = [k for k, v in info.items() if not _finite_number(v)]
        if bad:
            tally.bad_infos += 1
            tally.problem("info_values", seed, step, f"{agent}: {[(k, info[k]) for k in bad]}")


def _finite_number(val: Any) -> bool:
    # bool is an int subclass, but a flag reported as True/False is not the documented numeric info.
    return (
        isinstance(val, (int, float, np.number))
        and not isinstance(val, (bool, np.bool_))
        and math.isfinite(val)
    )


def play_episode(seed: int, max_time: float, tally: Tally) -> None:
    """Play soak episode ``seed`` with random actions, checking every output into ``tally``."""
    from primer_env import parallel_env

    settings = settings_for(seed)
    tally.cover(settings)
    env = parallel_env(**settings["env"], max_time=max_time)
    cfg = env.config
    assert cfg.deconfliction and cfg.loc_error_sigma > 0 and cfg.loc_error_bound > 0, "soak must test these"
    rng = np.random.default_rng([seed, 2])
    act_space = env.action_space(env.possible_agents[0])
    obs_space = env.observation_space(env.possible_agents[0])
    step = 0
    try:
        obs, infos = env.reset(seed=seed)
        check_observations(obs, env.agents, obs_space, tally, seed, step)
        check_infos(infos, env.agents, tally, seed, step)
        while env.agents:
            agents = list(env.agents)
            due = [a for a in agents if infos[a]["decision_due"]]
            if settings["actions"] == "due":
                acting = due
            elif settings["actions"] == "all":
                acting = agents
            else:
                acting = [a for a in agents if rng.random() < 0.5]
            actions = {a: rng.uniform(act_space.low, act_space.high).astype(np.float32) for a in acting}
            if cfg.latency_mode == "measured":
                for a in due:
                    # A due drone left without an action half the time reports a failed attempt.
                    if a in actions or rng.random() < 0.5:
                        env.set_compute_time(a, float(rng.uniform(0.0, 0.2)))
            obs, rewards, _, _, infos = env.step(actions)
            step += 1
            tally.steps += 1
            check_observations(obs, agents, obs_space, tally, seed, step)
            check_infos(infos, agents, tally, seed, step)
            bad = [a for a, r in rewards.items() if not _finite_number(r)]
            if bad:
                tally.nonfinite_rewards += 1
                tally.problem("nonfinite_rewards", seed, step, f"{[(a, rewards[a]) for a in bad]}")
        metrics = env.metrics()
        bad = [k for k, v in metrics.items() if not _finite_number(v)]
        if bad:
            tally.nonfinite_metrics += 1
            tally.problem("nonfinite_metrics", seed, step, f"{[(k, metrics[k]) for k in bad]}")
    except Exception as exc:  # the soak's job is to count them and go on
        tally.exceptions += 1
        tally.exception_kinds[f"{type(exc).__name__}: {str(exc)[:200]}"] += 1
        if len(tally.exception_records) < MAX_RECORDS:
            tally.exception_records.append(
                {
                    "type": type(exc).__name__,
                    "message": str(exc),
                    "seed": seed,
                    "step": step,
                    "settings": settings,
                    "traceback": traceback.format_exc(),
                }
            )
    finally:
        env.close()
    tally.episodes += 1


def rss_mb() -> tuple[float, str]:
    """Resident set size now in MiB (Linux), else the peak RSS so far; and which one it is."""
    try:
        with open("/proc/self/statm") as fh:
            pages = int(fh.read().split()[1])
        return pages * os.sysconf("SC_PAGE_SIZE") / 2**20, "statm"
    except (OSError, ValueError, IndexError, AttributeError):
        return _peak_rss_mb(), "getrusage_max"


def _peak_rss_mb() -> float:
    import resource

    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / 2**20 if sys.platform == "darwin" else peak / 2**10  # bytes on macOS, KiB elsewhere


def _sample(checkpoints: list[list[float]], episodes: int) -> str:
    gc.collect()  # so the sample measures live memory, not garbage awaiting a cycle
    mb, source = rss_mb()
    checkpoints.append([episodes, round(mb, 3)])
    return source


def slope_per_1000(checkpoints: list[list[float]]) -> float | None:
    """Least-squares slope of RSS (MiB) over episodes, per 1000 episodes; None under two episode counts."""
    x = np.array([c[0] for c in checkpoints], float)
    y = np.array([c[1] for c in checkpoints], float)
    if len(np.unique(x)) < 2:
        return None
    return float(np.polyfit(x, y, 1)[0] * 1000.0)


def soak(
    episodes: int,
    seed: int = 0,
    every: int = 500,
    max_time: float = DEFAULT_MAX_TIME,
    warmup: int = DEFAULT_WARMUP,
    progress: bool = True,
) -> dict[str, Any]:
    """Run the soak; returns the summary (keys :data:`SUMMARY_KEYS`)."""
    from tqdm import tqdm

    tally, warm = Tally(), Tally()
    checkpoints: list[list[float]] = []
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        for k in range(warmup):
            play_episode(WARMUP_SEED + k, max_time, warm)
        source = _sample(checkpoints, 0)
        start = time.perf_counter()
        bar = tqdm(total=episodes, desc="soak", unit="ep", mininterval=2.0, disable=not progress)
        for ep in range(episodes):
            play_episode(seed + ep, max_time, tally)
            bar.update(1)
            if (ep + 1) % every == 0:
                _sample(checkpoints, ep + 1)
                bar.set_postfix(fail=tally.failures, rss=f"{checkpoints[-1][1]:.0f}MB", refresh=False)
        bar.close()
        wall = time.perf_counter() - start
    if checkpoints[-1][0] != episodes:
        _sample(checkpoints, episodes)
    slope = slope_per_1000(checkpoints)
    summary = {
        "ok": tally.failures == 0 and warm.failures == 0,
        "episodes": tally.episodes,
        "warmup_episodes": warmup,
        # Warm-up episodes are checked like the others, but reported apart from the figures.
        "warmup_failures": warm.failures,
        "warmup_records": (warm.exception_records + warm.problem_records)[:MAX_RECORDS],
        "seeds": [seed, seed + episodes - 1],
        "max_time": max_time,
        "steps": tally.steps,
        "wall_time_s": round(wall, 3),
        "steps_per_s": round(tally.steps / wall, 1),
        "episodes_per_s": round(tally.episodes / wall, 2),
        "exceptions": tally.exceptions,
        "exception_kinds": dict(tally.exception_kinds),
        "exception_records": tally.exception_records,
        "observations_checked": tally.observations_checked,
        "nonfinite_obs": tally.nonfinite_obs,
        "out_of_space_obs": tally.out_of_space_obs,
        "bad_infos": tally.bad_infos,
        "nonfinite_rewards": tally.nonfinite_rewards,
        "nonfinite_metrics": tally.nonfinite_metrics,
        "problem_records": tally.problem_records,
        "rss_source": source,
        "rss_start_mb": checkpoints[0][1],
        "rss_end_mb": checkpoints[-1][1],
        "rss_max_mb": max(c[1] for c in checkpoints),
        "rss_peak_mb": round(_peak_rss_mb(), 3),
        "rss_slope_mb_per_1000_episodes": None if slope is None else round(slope, 4),
        "rss_checkpoints": checkpoints,
        "coverage": {k: dict(sorted(v.items())) for k, v in tally.coverage.items()},
        "python": platform.python_version(),
        "platform": platform.platform(),
    }
    return summary


def format_summary(s: dict[str, Any]) -> str:
    slope = s["rss_slope_mb_per_1000_episodes"]
    lines = [
        f"soak {'OK' if s['ok'] else 'FAILED'}: episodes={s['episodes']} "
        f"(seeds {s['seeds'][0]}..{s['seeds'][1]}, "
        f"+{s['warmup_episodes']} warm-up, {s['warmup_failures']} failed) max_time={s['max_time']} s",
        f"steps={s['steps']} wall={s['wall_time_s']:.1f} s steps/s={s['steps_per_s']:.1f} "
        f"episodes/s={s['episodes_per_s']:.2f}",
        f"exceptions={s['exceptions']} nonfinite_obs={s['nonfinite_obs']} "
        f"out_of_space_obs={s['out_of_space_obs']} bad_infos={s['bad_infos']} "
        f"nonfinite_rewards={s['nonfinite_rewards']} nonfinite_metrics={s['nonfinite_metrics']} "
        f"(observations checked: {s['observations_checked']})",
        f"RSS ({s['rss_source']}) start={s['rss_start_mb']:.1f} MB end={s['rss_end_mb']:.1f} MB "
        f"max={s['rss_max_mb']:.1f} MB peak={s['rss_peak_mb']:.1f} MB "
        f"slope={'n/a' if slope is None else f'{slope:+.3f}'} MB/1000 episodes "
        f"({len(s['rss_checkpoints'])} checkpoints)",
    ]
    for kind, n in s["exception_kinds"].items():
        lines.append(f"  {n} x {kind}")
    for rec in s["exception_records"][:5]:
        lines.append(f"  first at seed {rec['seed']} step {rec['step']}: {rec['settings']}")
    for rec in s["problem_records"][:5]:
        lines.append(f"  {rec['kind']} at seed {rec['seed']} step {rec['step']}: {rec['detail']}")
    return "\n".join(lines)


def plot_rss(summary: dict[str, Any], path: str | Path) -> None:
    """The RSS checkpoints against episodes, with their least-squares line, as an image at
    ``path`` (matplotlib, imported here: the soak itself needs no plotting)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    episodes, rss = np.array(summary["rss_checkpoints"], float).T
    fig, ax = plt.subplots(figsize=(6.4, 3.2))
    ax.plot(episodes, rss, "o-", ms=3, label="RSS after gc")
    slope = summary["rss_slope_mb_per_1000_episodes"]
    if slope is not None:  # (None: under two checkpoints to fit)
        line = np.polyval(np.polyfit(episodes, rss, 1), episodes)
        ax.plot(episodes, line, "--", label=f"least squares: {slope:+.3f} MB / 1000 episodes")
    ax.set_xlabel("episodes")
    ax.set_ylabel("RSS [MB]")
    ax.set_title(f"soak: {summary['episodes']:,} episodes, {summary['exceptions']} exceptions")
    ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=10000)
    parser.add_argument("--seed", type=int, default=0, help="first episode's seed (>= 0)")
    parser.add_argument("--every", type=int, default=500, help="episodes between RSS samples")
    parser.add_argument("--out", default=None, help="write the summary JSON here")
    parser.add_argument("--max-time", type=float, default=DEFAULT_MAX_TIME, help="episode length, sim s")
    parser.add_argument(
        "--warmup", type=int, default=DEFAULT_WARMUP, help="episodes before the first RSS sample"
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--plot", default=None, help="also draw the RSS against episodes here (PNG)")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be >= 1, got {args.episodes}")
    if args.seed < 0:
        parser.error(f"--seed must be >= 0 (NumPy seeds are non-negative), got {args.seed}")
    if args.every < 1:
        parser.error(f"--every must be >= 1, got {args.every}")
    if not (math.isfinite(args.max_time) and args.max_time > 0):
        parser.error(f"--max-time must be a finite number > 0, got {args.max_time}")
    if args.warmup < 0:
        parser.error(f"--warmup must be >= 0, got {args.warmup}")
    if args.out is not None and Path(args.out).is_dir():
        parser.error(f"--out must be a file path, got the directory {args.out}")
    summary = soak(args.episodes, args.seed, args.every, args.max_time, args.warmup, not args.no_progress)
    print(format_summary(summary), flush=True)
    if args.out is not None:
        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(summary, indent=1) + "\n")
        print(f"wrote {out}")
    if args.plot is not None:
        plot_rss(summary, args.plot)
        print(f"wrote {args.plot}")
    return 0 if summary["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
