"""The drone's camera, limits and size: defined once, and the same for the world and its planners."""

import dataclasses
import logging

import numpy as np
import pytest

import primer_env
from experts import Expert, ExpertConfig
from experts.config import override_lines
from experts.planner import ExpertPlanner
from primer_env.config import EnvConfig
from primer_env.core.camera import Camera
from primer_env.core.vehicle import CAMERA, DRONE_SIZE, LIMITS
from primer_il.config import TrainConfig, settings_from
from primer_il.evaluate import config_from_args, make_planner
from primer_il.overrides import compose_checked
from primer_il.paths import CONFIG_DIR


def _train(*overrides: str):
    cfg = compose_checked(list(overrides), CONFIG_DIR, "train", TrainConfig, ("mix",))
    return settings_from(cfg, overrides)[0]


def _fov_term(config: ExpertConfig, off_axis_deg: float) -> float:
    """The expert's FOV term for a resting obstacle ``off_axis_deg`` to the side of a hovering
    drone's camera axis (negative: in view)."""
    nlp = Expert(config).nlp(1, 0)
    x = np.concatenate([np.zeros(21), [3.0], np.zeros(nlp.num_x - 22)])
    side = np.tan(np.deg2rad(off_axis_deg)) * 2.0
    ctrl = np.tile([2.0, side, 0.0], (1, 10, 1))
    params = nlp.pack_params(
        np.zeros(3), np.zeros(3), 0.0, np.zeros(3), ctrl, np.full((1, 3), 0.3), np.zeros((1, 3))
    )
    return float(nlp.cost_terms(x, params)[4])


def test_the_env_the_camera_and_the_expert_default_to_the_same_drone():
    env, expert = EnvConfig(), ExpertConfig()
    assert env.camera == Camera() == CAMERA and env.limits == LIMITS == expert.limits
    assert env.drone_size == expert.drone_size == DRONE_SIZE
    assert expert.physical_mismatches(env) == {}


def test_training_with_another_camera_labels_with_it():
    settings = _train("env.fov_x_deg=90")
    assert settings.expert.fov_x_deg == settings.eval_env.fov_x_deg == 90.0
    assert settings.expert_overrides == () and override_lines(settings.expert, settings.env) == []
    # An obstacle 41 deg off the axis: outside the 76 deg camera's cone, inside the 90 deg one's.
    assert _fov_term(ExpertConfig(), 41.0) > 0.0 > _fov_term(settings.expert, 41.0)


def test_an_expert_setting_given_on_purpose_is_kept_and_logged():
    settings = _train("env.fov_x_deg=90", "expert.fov_x_deg=60", "expert.limits.v=3")
    assert settings.expert.fov_x_deg == 60.0 and settings.expert.limits.v == 3.0
    assert settings.expert.limits.a == settings.env.a_max  # the limits not given follow the env
    assert set(settings.expert_overrides) == {"fov_x_deg", "limits.v"}
    assert override_lines(settings.expert, settings.env) == [
        "explicit override: the expert plans with fov_x_deg=60, the env flies 90",
        "explicit override: the expert plans with limits.v=3, the env flies 2",
    ]


def test_validation_flights_on_another_drone_are_refused():
    with pytest.raises(ValueError, match="eval_env differs from env in fov_x_deg"):
        _train("env.fov_x_deg=90", "eval_env.fov_x_deg=60")
    with pytest.raises(ValueError, match="mix variant 0 differs from env in v_max"):
        _train("mix.variants=[{v_max: 3.0}]")


def test_evaluate_builds_the_expert_for_the_envs_drone():
    cfg = config_from_args(["planner=parm_star", "env.fov_x_deg=90", "env.j_max=20"])
    planner = make_planner(cfg, EnvConfig(**dataclasses.asdict(cfg.env)))
    assert planner.expert.cfg.fov_x_deg == 90.0 and planner.expert.cfg.limits.j == 20.0


def test_an_expert_for_another_drone_is_refused_unless_asked_for(caplog):
    env = primer_env.parallel_env(scenario="single_trefoil", fov_x_deg=90.0, max_time=0.3)
    obs, infos = env.reset(seed=0)
    with pytest.raises(ValueError, match=r"fov_x_deg 76 \(env 90\)"):
        ExpertPlanner(Expert(ExpertConfig())).actions(env, obs, infos)
    with caplog.at_level(logging.WARNING):
        ExpertPlanner(Expert(ExpertConfig(max_cpu_time=60)), overrides=("fov_x_deg",)).actions(
            env, obs, infos
        )
    assert "explicit override: the expert plans with fov_x_deg=76, the env flies 90" in caplog.text
    ExpertPlanner(Expert(ExpertConfig().for_env(env.unwrapped.config))).actions(env, obs, infos)  # no error


def test_the_students_selection_scores_with_the_envs_drone():
    from primer_il.planners import build_planner

    env = primer_env.parallel_env(scenario="single_trefoil", fov_x_deg=90.0, v_max=3.0)
    obs, infos = env.reset(seed=0)
    student = build_planner("primer")
    student.actions(env, obs, infos)
    assert student._config_for(env.unwrapped.config).fov_x_deg == 90.0
    assert student._config_for(env.unwrapped.config).limits.v == 3.0
