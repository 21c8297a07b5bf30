"""Flights that also count ``blind``: the seconds per episode in which a drone still flying was
within 2 m of an obstacle whose track was older than 0.5 s
(``primer_env.core.metrics.STALE_TRACK_AGE``), summed over (drone, obstacle) pairs and read at
every env step. The environments: ``single`` is ``paper_single``'s trefoil (fixed latency 0.15 s);
``1`` / ``3`` are drones in ``paper_multi``'s exchange (deconfliction on, measured latency, or the
fixed 0.15 s with ``fixed=True``)."""

import numpy as np

from primer_env.core.metrics import STALE_TRACK_AGE
from primer_il.evaluation import fly

NEAR = 2.0  # m, centre to centre


def env_kwargs(cell: str, fixed: bool = False) -> dict:
    if cell == "single":
        return dict(scenario="single_trefoil", max_time=30.0, compute_latency=0.15)
    latency = dict(latency_mode="fixed", compute_latency=0.15) if fixed else dict(latency_mode="measured")
    return dict(scenario="position_exchange", num_drones=int(cell), num_obstacles=2, radius=3.0,
                obstacle_size=0.5, v_max=2.0, a_max=10.0, j_max=30.0, deconfliction=True,
                max_time=30.0, **latency)  # fmt: skip


class _Watched:
    """``planner``, and before each of its decisions a look at the swarm it decides for."""

    def __init__(self, planner) -> None:
        self.planner = planner
        self.blind = 0.0

    def warm_up(self, obs) -> None:
        if hasattr(self.planner, "warm_up"):
            self.planner.warm_up(obs)

    def actions(self, env, obs, infos):
        sw = env.unwrapped.swarm
        if sw.obstacles.num:
            where = sw.obstacles.position(np.array([sw.t]))[0]
            dist = np.linalg.norm(sw.true_pos[:, None] - where, axis=-1)
            near = (dist < NEAR) & (sw.perception.age(sw.t) > STALE_TRACK_AGE) & ~sw.arrived[:, None]
            self.blind += float(near.sum()) * sw.cfg.substeps * sw.cfg.sim_dt
        return self.planner.actions(env, obs, infos)


def fly_watched(planner, kw: dict, seeds) -> list[dict]:
    """:func:`primer_il.evaluation.fly`, each episode's metrics with ``blind`` added."""
    watched = _Watched(planner)

    def on_episode(seed, metrics, env) -> None:
        metrics["blind"] = watched.blind
        watched.blind = 0.0

    return fly(watched, kw, seeds, on_episode)


def summary(label: str, res: list[dict]) -> str:
    ok = [r for r in res if r["success"] == 1]
    bad = [int(r["seed"]) for r in res if r["success"] < 1]

    def mean(key: str, rows: list) -> float:
        return float(np.mean([r[key] for r in rows])) if rows else float("nan")

    return (
        f"{label}: {len(ok)}/{len(res)} travel {mean('travel_time', ok):.3f} s cost {mean('cost', ok):.2f} "
        f"(fov {mean('cost_fov', ok):.2f}) fov_rate {mean('fov_rate', res):.3f} "
        f"blind {mean('blind', res):.3f} s "
        f"compute {np.median([r['compute_time_median_ms'] for r in res]):.2f} ms failed {bad}"
    )
