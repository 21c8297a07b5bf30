"""Fly seeded episodes with a planner and summarize their metrics (docs/environment.md#metrics)."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any, Protocol

import numpy as np

import primer_env


class Planner(Protocol):
    def actions(self, env: Any, obs: dict, infos: dict) -> dict[str, np.ndarray]: ...


#: The metrics averaged over episodes in summaries (success as a rate).
SUMMARY_KEYS = (
    "success", "travel_time", "collisions_drone_drone", "collisions_drone_obstacle", "collisions_stale_track",
    "fov_rate", "max_cont_fov_frames", "transl_violation_rate", "yaw_violation_rate",
    "compute_time_median_ms", "cost",
)  # fmt: skip


def fly(
    planner: Planner,
    env_kwargs: dict,
    seeds: Iterable[int],
    on_episode: Callable[[int, dict[str, float], Any], None] | None = None,
) -> list[dict[str, float]]:
    """One episode per seed with ``planner`` deciding for every due drone; each episode's metrics.

    ``on_episode(seed, metrics, env)`` (if given) is called after each episode, before the next
    reset (the env still holds the finished episode).

    A planner with a ``warm_up(observations)`` method gets the first episode's initial
    observations before any step, so one-time set-up (building NLPs, compiling) is not reported
    as the first plans' compute time.
    """
    env = primer_env.parallel_env(**env_kwargs)
    results = []
    warm = not hasattr(planner, "warm_up")
    try:
        for seed in seeds:
            obs, infos = env.reset(seed=int(seed))
            if not warm:
                planner.warm_up(obs)
                warm = True
            while env.agents:
                obs, _, _, _, infos = env.step(planner.actions(env, obs, infos))
            results.append({"seed": float(seed), **env.metrics()})
            if on_episode is not None:
                on_episode(int(seed), results[-1], env)
    finally:
        env.close()
    return results


def decision_states(
    env_kwargs: dict,
    count: int,
    seed: int = 0,
    planner: Planner | None = None,
    seeds_used: list[int] | None = None,
) -> list[dict]:
    """``count`` decision-due observations from episodes on seeds ``seed, seed + 1, ...``, flown
    by ``planner`` (default: every due drone straight to its goal). The seeds of the episodes
    they come from are appended to ``seeds_used``, if given."""
    from primer_env.baseline import straight_to_goal

    env = primer_env.parallel_env(**env_kwargs)
    out: list[dict] = []
    try:
        while len(out) < count:
            obs, infos = env.reset(seed=seed)
            if seeds_used is not None:
                seeds_used.append(seed)
            while env.agents and len(out) < count:
                due = [a for a in env.agents if infos[a]["decision_due"]]
                out += [obs[a] for a in due]
                if planner is None:
                    actions = {a: straight_to_goal(obs[a]) for a in due}
                else:
                    actions = planner.actions(env, obs, infos)
                obs, _, _, _, infos = env.step(actions)
            seed += 1
    finally:
        env.close()
    return out[:count]


def mean_travel_time(results: list[dict[str, float]]) -> float:
    """Mean travel time over the episodes in which every drone arrived (NaN when none did).

    The env's travel time ends at the last arrival, which a collided or timed-out episode
    never reaches: its elapsed time would count a crash at 2 s as a fast flight. The benchmark's
    tables and figures use this mean too."""
    arrived = [r["travel_time"] for r in results if r["all_arrived"]]
    return float(np.mean(arrived)) if arrived else float("nan")


def summarize(results: list[dict[str, float]]) -> dict[str, float]:
    """Means over episodes of :data:`SUMMARY_KEYS`, except the travel time (its mean over the
    episodes in which every drone arrived, :func:`mean_travel_time`) and the compute time (the
    median of the episodes' medians); ``episodes`` and ``arrived`` count them."""
    if not results:
        raise ValueError("results must hold at least one episode")
    out = {k: float(np.mean([r[k] for r in results])) for k in SUMMARY_KEYS}
    out["travel_time"] = mean_travel_time(results)
    out["compute_time_median_ms"] = float(np.median([r["compute_time_median_ms"] for r in results]))
    out["episodes"] = float(len(results))
    out["arrived"] = float(sum(bool(r["all_arrived"]) for r in results))
    return out
