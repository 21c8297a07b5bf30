"""The soak check (``python -m primer_env.soak``): a tiny soak passes, and each check can fail."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from primer_env import soak
from primer_env.env import INFO_KEYS, UAVSwarmEnv
from primer_env.simulation import Swarm

# Short episodes keep the tests fast; the soak's own default is longer.
TINY = {"every": 10, "max_time": 1.0, "warmup": 1, "progress": False}


def _assert_clean(summary: dict, episodes: int) -> None:
    assert set(summary) == set(soak.SUMMARY_KEYS)
    assert summary["ok"] is True
    assert summary["episodes"] == episodes
    assert summary["steps"] > episodes
    for key in ("exceptions", "nonfinite_obs", "out_of_space_obs", "bad_infos", "nonfinite_rewards",
                "nonfinite_metrics", "warmup_failures"):  # fmt: skip
        assert summary[key] == 0, (key, summary["exception_records"], summary["problem_records"])
    assert summary["observations_checked"] >= summary["steps"]
    assert [c[0] for c in summary["rss_checkpoints"]] == list(range(0, episodes + 1, 10))
    assert summary["rss_start_mb"] > 0 and summary["rss_max_mb"] >= summary["rss_end_mb"]
    assert summary["rss_slope_mb_per_1000_episodes"] is not None


def test_cli_tiny_soak_exits_zero_and_writes_every_field(tmp_path: Path) -> None:
    out = tmp_path / "sub" / "soak.json"
    cmd = [sys.executable, "-m", "primer_env.soak", "--episodes", "30", "--every", "10", "--max-time", "1.0",
           "--warmup", "1", "--no-progress", "--out", str(out), "--plot", str(tmp_path / "rss.png"),
           ]  # fmt: skip
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "soak OK" in res.stdout and "steps/s=" in res.stdout and "slope=" in res.stdout
    _assert_clean(json.loads(out.read_text()), 30)
    assert (tmp_path / "rss.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_function_tiny_soak_covers_the_settings_spread() -> None:
    summary = soak.soak(30, seed=1000, **TINY)
    _assert_clean(summary, 30)
    cov = summary["coverage"]
    assert set(cov["scenario"]) == set(soak.SCENARIO_CYCLE)
    assert set(cov["perception"]) == set(soak.PERCEPTION_CYCLE)
    assert summary["seeds"] == [1000, 1029]


def test_settings_keep_deconfliction_and_localization_error_on() -> None:
    for seed in range(60):
        s = soak.settings_for(seed)
        assert s == soak.settings_for(seed)  # a seed replays its settings
        env = s["env"]
        assert env["deconfliction"] and env["loc_error_sigma"] > 0 and env["loc_error_bound"] > 0
        assert 1 <= env["num_drones"] <= 6 and 0 <= env["num_obstacles"] <= 6
        if env["scenario"] == "single_trefoil":
            assert (env["num_drones"], env["num_obstacles"]) == (1, 1)


def test_nan_observation_is_counted_and_fails_the_soak(monkeypatch: pytest.MonkeyPatch) -> None:
    original = UAVSwarmEnv._observations

    def poisoned(self: UAVSwarmEnv) -> dict:
        obs = original(self)
        if obs:
            first = next(iter(obs.values()))
            first["own"] = first["own"].copy()
            first["own"][0] = np.nan
        return obs

    monkeypatch.setattr(UAVSwarmEnv, "_observations", poisoned)
    summary = soak.soak(3, **TINY)
    assert summary["nonfinite_obs"] > 0 and summary["ok"] is False
    assert summary["out_of_space_obs"] == 0  # a NaN is counted once, as non-finite
    assert summary["problem_records"][0]["kind"] == "nonfinite_obs"


def test_out_of_space_observation_is_counted() -> None:
    env = UAVSwarmEnv(num_drones=2, num_obstacles=1)
    obs, _ = env.reset(seed=0)
    space = env.observation_space("drone_0")
    obs["drone_0"]["obstacles"] = obs["drone_0"]["obstacles"] + 3.0
    tally = soak.Tally()
    soak.check_observations(obs, env.agents, space, tally, seed=0, step=0)
    assert (tally.out_of_space_obs, tally.nonfinite_obs, tally.observations_checked) == (1, 0, 2)
    assert "obstacles" in tally.problem_records[0]["detail"]


def test_bad_infos_are_counted() -> None:
    good = {k: 0.0 for k in INFO_KEYS}
    infos = {
        "a": good,
        "b": {**good, "collision": True},  # a bool, not the documented number
        "c": {**good, "lookahead": float("nan")},
        "d": {k: v for k, v in good.items() if k != "sim_time"},
    }
    tally = soak.Tally()
    soak.check_infos(infos, list(infos), tally, seed=0, step=0)
    assert tally.bad_infos == 3
    assert [r["kind"] for r in tally.problem_records] == ["info_values", "info_values", "info_keys"]


def test_exceptions_are_recorded_and_the_soak_goes_on(monkeypatch: pytest.MonkeyPatch) -> None:
    def broken(self: Swarm) -> None:
        raise FloatingPointError("injected")

    monkeypatch.setattr(Swarm, "advance", broken)
    summary = soak.soak(4, seed=7, **TINY)
    assert summary["episodes"] == 4 and summary["exceptions"] == 4 and summary["warmup_failures"] == 1
    assert summary["exception_kinds"] == {"FloatingPointError: injected": 4}
    rec = summary["exception_records"][0]
    assert (rec["type"], rec["seed"], rec["step"]) == ("FloatingPointError", 7, 0)
    assert "injected" in rec["traceback"] and rec["settings"] == soak.settings_for(7)


def test_cli_exits_nonzero_when_something_failed(monkeypatch: pytest.MonkeyPatch, capsys) -> None:
    monkeypatch.setattr(Swarm, "advance", lambda self: (_ for _ in ()).throw(RuntimeError("boom")))
    assert soak.main(["--episodes", "2", "--every", "1", "--max-time", "1.0", "--no-progress"]) == 1
    assert "soak FAILED" in capsys.readouterr().out


@pytest.mark.parametrize(
    "args",
    [["--episodes", "0"], ["--every", "0"], ["--seed", "-1"], ["--max-time", "0"], ["--max-time", "nan"],
     ["--warmup", "-1"]],
)  # fmt: skip
def test_cli_rejects_bad_arguments(args: list[str], capsys) -> None:
    with pytest.raises(SystemExit) as err:
        soak.main(args)
    assert err.value.code == 2
    assert "must be" in capsys.readouterr().err


def test_cli_rejects_a_directory_as_out(tmp_path: Path) -> None:
    with pytest.raises(SystemExit):
        soak.main(["--episodes", "1", "--out", str(tmp_path)])


def test_slope_is_a_least_squares_fit() -> None:
    pts = [[0, 100.0], [500, 101.0], [1000, 102.0], [1500, 103.0]]
    assert soak.slope_per_1000(pts) == pytest.approx(2.0)
    assert soak.slope_per_1000([[0, 5.0], [0, 6.0]]) is None


def test_rss_is_measured() -> None:
    mb, source = soak.rss_mb()
    assert mb > 1.0 and source in ("statm", "getrusage_max")


def test_soak_imports_neither_torch_nor_casadi() -> None:
    code = "import sys, primer_env.soak; print(sorted(m for m in ('torch', 'casadi') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
