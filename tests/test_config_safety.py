"""Configuration safety across the public entry points: a bad value stops at start, naming the field.

The training CLI's cases are in ``tests/primer_il/test_train_cli.py``, the benchmark's in
``tests/primer_il/benchmark/``, the environment constructor's in ``tests/primer_env/test_env.py``;
here are the evaluation CLI, the Gymnasium single-drone view, and the expert and policy settings.
"""

import gymnasium
import pytest

import primer_env  # noqa: F401  (registers primer/UAVSingle-v0)
from experts.config import ExpertConfig
from primer_il import evaluate
from primer_il.policy import PolicyConfig


@pytest.mark.parametrize(
    ("overrides", "named", "accepted"),
    [
        (["planner=nope"], "planner", "parm, parm_star, primer"),
        (["planner.name=nope"], "planner", "('primer', 'parm', 'parm_star')"),
        (["env.max_time=-1"], "max_time", "> 0"),
        (["env.sim_dt=0"], "sim_dt", "> 0"),
        (["env.fov_x_deg=180"], "fov_x_deg", "(0, 180)"),
        (["env.fov_y_deg=-3"], "fov_y_deg", "(0, 180)"),
        (["env=random", "env.num_obstacles=5", "env.max_obstacles=2"], "max_obstacles", "fewer than the 5"),
        (["env=position_exchange", "env.num_drones=4", "env.max_agents=2"], "max_agents", "than the 3"),
        (["episodes=0"], "episodes", ">= 1"),
        (["planner.precision=int4"], "precision", "fp32"),
        (["env.latency_mode=later"], "latency_mode", "('fixed', 'measured')"),
        (["env.perception=psychic"], "perception", "tracking"),
        (["env.decision_dt=0.015"], "decision_dt", "multiple of sim_dt"),
        (["env.loc_error_sigma=-0.1"], "loc_error_sigma", ">= 0"),
        (["env.nope=1"], "env.nope", ""),
        (["env.scenario=moon"], "scenario", "position_exchange"),
        (["env=moon"], "env", "position_exchange, random, single_trefoil"),
        (["env=position_exchange", "env.num_drones=0"], "num_drones", ">= 1"),
        (["planner.weights.time=-1"], "time", ">= 0"),
        (["planner=parm_star", "planner.weights.fov=-2"], "fov", ">= 0"),
        (["planner.weights.speed=1"], "planner.weights.speed", ""),
        (["planner.num_trajs=3"], "num_trajs=3", "K=6"),
        (["planner=parm_star", "planner.refine=true"], "refine", "planner=primer"),
        (["planner=parm_star", "planner.clearance=0.1"], "clearance", "planner=primer"),
        (["planner=parm", "planner.companions=[]"], "companions", "planner=primer"),
        (["planner.clearance=-0.1"], "clearance", ">= 0"),
        (["planner=parm", "planner.retime=false", "planner.mirror=false"], "mirror, retime", "primer"),
        (["torch_threads=0"], "torch_threads", ">= 1"),
        (["seed=-1"], "seed", "[0, 2**32 - episodes]"),
        (["scenario=random"], "scenario", "the config accepts"),
    ],
)
def test_evaluate_rejects_a_bad_setting_naming_it(overrides, named, accepted, capsys):
    with pytest.raises(SystemExit) as exit_:
        evaluate.main([*overrides, "episodes=1"] if overrides[0] != "episodes=0" else overrides)
    assert exit_.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("primer_il.evaluate: error:"), lines
    assert named in lines[0] and accepted in lines[0], lines[0]


@pytest.mark.parametrize(
    ("kwargs", "named"),
    [
        ({"num_drones": 2}, "num_drones"),
        ({"fov_depth": 0.0}, "fov_depth"),
        ({"max_time": float("inf")}, "max_time"),
        ({"backoff_steps": -1}, "backoff_steps"),
        ({"wind": 3.0}, "wind"),
    ],
)
def test_the_gymnasium_view_rejects_bad_arguments(kwargs, named):
    with pytest.raises(ValueError, match=named):
        gymnasium.make("primer/UAVSingle-v0", **kwargs)


@pytest.mark.parametrize(
    ("data", "named"),
    [
        ({"num_trajs": 0}, "num_trajs"),
        ({"variant": "parm_plus", "num_trajs": 1}, "variant"),
        ({"fov_x_deg": 200.0}, "fov_x_deg"),
        ({"bogus": 1}, "bogus"),
        ({"max_cpu_time": -1.0}, "max_cpu_time"),
    ],
)
def test_expert_settings_are_checked(data, named):
    with pytest.raises(ValueError, match=named):
        ExpertConfig.from_dict(data)


def test_policy_shape_is_checked():
    with pytest.raises(ValueError, match=r"policy\.lstm_hidden"):
        PolicyConfig(lstm_hidden=0)
