"""The expert configs load and validate; an expert drives a drone in the environment."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

import primer_env
from experts import Expert, ExpertConfig
from experts.expert import STATUSES
from experts.planner import ExpertPlanner

CONFIGS = Path(__file__).resolve().parents[2] / "configs" / "expert"


@pytest.mark.parametrize("name", ["parm", "parm_star"])
def test_config_files_build_the_expert(name: str) -> None:
    cfg = ExpertConfig.from_dict(yaml.safe_load((CONFIGS / f"{name}.yaml").read_text()))
    assert cfg.variant == name
    assert (cfg.limits.v, cfg.limits.a, cfg.limits.j) == (2.0, 10.0, 30.0)  # the paper's limits


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"variant": "parm_plus"}, "variant"),
        ({"num_trajs": 0}, "num_trajs"),
        ({"fov_samples": 28}, "fov_samples"),
        ({"max_cpu_time": -1.0}, "max_cpu_time"),
        ({"margin": float("nan")}, "margin"),
        ({"prediction_margin": -0.1}, "prediction_margin"),
        ({"time_factor": 0.5}, "time_factor"),
        ({"fov_y_deg": 0.0}, "fov_y_deg"),
        ({"fov_y_deg": 180.0}, "fov_y_deg"),
        ({"elliptic_fov": "yes"}, "elliptic_fov"),
        ({"colour": 1}, "colour"),
    ],
)
def test_bad_settings_name_the_field(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        ExpertConfig.from_dict(kwargs)


def test_expert_drives_a_drone_with_measured_latency() -> None:
    env = primer_env.parallel_env(scenario="single_trefoil", perception="oracle", latency_mode="measured")
    planner = ExpertPlanner(Expert(ExpertConfig(variant="parm_star")))
    obs, infos = env.reset(seed=0)
    planner.warm_up(obs)
    start = env.unwrapped.swarm.true_pos[0].copy()
    runs = 0
    # With measured latency a plan reaches the drone only after its solve's wall-clock time, so on
    # a slow or busy machine it moves later: fly until it has moved 0.3 m (at most 10 s).
    moved = 0.0
    for _ in range(100):
        due = infos["drone_0"]["decision_due"]
        actions = planner.actions(env, obs, infos)
        runs += len(planner.last_labels["drone_0"].statuses) if due else 0
        obs, _, _, _, infos = env.step(actions)
        moved = float(np.linalg.norm(env.unwrapped.swarm.true_pos[0] - start))
        if moved > 0.3:
            break
    metrics = env.metrics()
    assert metrics["plans_committed"] >= 1
    assert metrics["compute_time_median_ms"] > 0  # the solves' wall-clock times reached the env
    # Every IPOPT run of the drone's solves is counted once, the warm-up's not at all.
    assert sum(planner.solve_statuses.values()) == runs > 0
    assert set(planner.solve_statuses) <= set(STATUSES)
    assert moved > 0.3 and metrics["collisions_drone_obstacle"] == 0
