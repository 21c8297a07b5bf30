"""The real CLI with tiny budgets: a full run, a killed-and-resumed run, and bad input."""

import json
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf
from training_runs import TINY, assert_same_run, manifest, train_cli

from primer_il.checkpoint import load_policy
from primer_il.curves import read_scalars
from primer_il.dagger import DaggerConfig, final_round


def test_a_tiny_run_writes_everything(tiny_run):
    run, seconds = tiny_run
    print(f"tiny run: {seconds:.1f} s")
    state = json.loads((run / "state.json").read_text())
    assert state["completed_rounds"] == 2 and [h["round"] for h in state["history"]] == [0, 1]
    assert state["final_round"] == final_round(state["history"])
    assert [e["round"] for e in manifest(run)] == [0, 1]
    assert sorted(p.name for p in (run / "checkpoints").iterdir()) == ["round_000.pt", "round_001.pt"]
    policy = load_policy(run / "policy.pt")
    assert sum(p.numel() for p in policy.parameters()) > 3_000_000
    tags = read_scalars(run / "tb")
    for tag in ("train/loss_pos", "train/loss_yaw", "dagger/beta", "expert/solve_time_ms",
                "expert/failure_rate", "eval/success_rate", "eval/fov_rate"):  # fmt: skip
        assert tag in tags, tag
    assert tags["dagger/beta"][1] == [1.0, 0.0]
    assert (run / "curves.png").stat().st_size > 10_000
    assert (run / ".hydra" / "config.yaml").exists()
    log = (run / "train.log").read_text()
    assert "round 0: beta 1.00" in log and "round 1: beta 0.00" in log and "final policy: round" in log
    assert "training on cpu" in log or "training on cuda" in log
    assert "[tensorboard]" not in log


def _started_until_round_0(run, **popen) -> subprocess.Popen:
    """A tiny run in ``run``, started in the background and left running once round 0 is complete."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "primer_il.train", *TINY, f"hydra.run.dir={run}"],
        stdout=subprocess.DEVNULL,
        **popen,
    )
    state_path = run / "state.json"
    deadline = time.monotonic() + 240
    while not (state_path.exists() and json.loads(state_path.read_text())["completed_rounds"] >= 1):
        assert proc.poll() is None, "the run ended before round 0 was seen complete"
        assert time.monotonic() < deadline, "round 0 did not complete in time"
        time.sleep(0.2)
    return proc


def test_a_killed_run_resumes_with_the_same_data(tiny_run, tmp_path):
    reference, _ = tiny_run
    run = tmp_path / "run"
    proc = _started_until_round_0(run, stderr=subprocess.DEVNULL)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert json.loads((run / "state.json").read_text())["completed_rounds"] == 1
    resumed = train_cli(f"resume={run}", timeout=300)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert "resuming" in resumed.stdout
    assert_same_run(run, reference)


def _ctrl_c_as_in_a_terminal() -> None:
    """A process started in the background (CI, a shell's ``&``) inherits SIGINT ignored, and Python
    then never raises KeyboardInterrupt; a terminal's Ctrl-C reaches a process that does not."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_ctrl_c_says_what_was_kept_and_the_resume_continues_it(tiny_run, tmp_path):
    reference, _ = tiny_run
    run = tmp_path / "run"
    proc = _started_until_round_0(run, stderr=subprocess.PIPE, text=True, preexec_fn=_ctrl_c_as_in_a_terminal)
    proc.send_signal(signal.SIGINT)
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 130, stderr[-3000:]
    assert "Traceback" not in stderr, stderr[-3000:]
    last = stderr.strip().splitlines()[-1]
    assert last.startswith("primer_il.train: interrupted; rounds 0..0 are kept in"), last
    assert last.endswith(f"continue with: python -m primer_il.train resume={run}"), last
    resumed = train_cli(f"resume={run}", timeout=300)
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    assert_same_run(run, reference)


@pytest.mark.parametrize(
    ("override", "named"),
    [
        ("dagger.rouns=3", "dagger.rouns"),
        ("dagger.rounds=-1", "dagger.rounds"),
        ("dagger.rounds=abc", "dagger.rounds"),
        ("dagger.alpha=-1", "dagger.alpha"),
        ("dagger.pos_weight=-1", "dagger.pos_weight"),
        ("policy.num_candidates=0", "policy.num_candidates"),
        ("executor=threads", "executor"),
        ("env.sim_dt=-0.01", "sim_dt"),
        ("expert.num_trajs=7", "num_trajs"),
        ("dagger.lr_schedule=step", "dagger.lr_schedule"),
        ("dagger.lr_min=0.1", "dagger.lr_min"),
        ("dagger.shrink=maybe", "dagger.shrink"),
        ("dagger.refine=maybe", "dagger.refine"),
        ("dagger.refit_epochs=-1", "dagger.refit_epochs"),
        ("mix=nope", "mix"),
        ("device=tpu", "device"),
        ("mix.variants=[{scenario: nope}]", "mix.variants[0]"),
    ],
)
def test_bad_config_fails_at_start_with_one_line(override, named, tmp_path):
    proc = train_cli(override, f"hydra.run.dir={tmp_path / 'run'}", timeout=120)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and named in lines[0], proc.stderr
    assert not (tmp_path / "run" / "shards").exists()


def test_resume_needs_a_run_directory(tmp_path):
    proc = train_cli(f"resume={tmp_path}", timeout=120)
    assert proc.returncode == 2 and "not a training run directory" in proc.stderr


def test_evaluate_reports_a_missing_checkpoint(tmp_path):
    missing = tmp_path / "nope.pt"
    proc = subprocess.run(
        [sys.executable, "-m", "primer_il.evaluate", f"planner.checkpoint={missing}", "episodes=1"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("primer_il.evaluate: error: checkpoint")
    assert f"{str(missing)!r} does not exist" in lines[0]


def test_evaluate_flies_the_trained_policy(tiny_run, tmp_path):
    run, _ = tiny_run
    out = tmp_path / "eval.json"
    proc = subprocess.run(
        [sys.executable, "-m", "primer_il.evaluate", f"planner.checkpoint={run / 'policy.pt'}", "episodes=1",
         "env.max_time=2", f"output={out}"],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "| summary |" in proc.stdout and "in which every drone arrived" in proc.stdout
    summary = json.loads(out.read_text())["summary"]
    assert summary["episodes"] == 1 and 0.0 <= summary["success"] <= 1.0


def test_the_final_policy_is_the_best_held_out_round():
    history = [
        {"round": 0, "eval_success": 0.5, "eval_cost": 10.0},
        {"round": 1, "eval_success": 0.9, "eval_cost": 40.0},
        {"round": 2, "eval_success": 0.9, "eval_cost": 30.0},
        {"round": 3, "eval_success": 0.6, "eval_cost": 5.0},
    ]
    assert final_round(history) == 2
    assert final_round([{"round": 0}, {"round": 1}]) == 1  # no evaluation: the last round
    with pytest.raises(ValueError):
        final_round([])


def test_the_default_config_trains_on_the_papers_scenarios():
    from primer_il.config import TrainConfig, settings_from
    from primer_il.overrides import compose_checked
    from primer_il.train import CONFIG_DIR

    cfg = compose_checked([], CONFIG_DIR, "train", TrainConfig, ("mix",))
    settings, _ = settings_from(cfg)  # every variant is a valid EnvConfig
    shapes = [(e.scenario, e.num_drones, e.num_obstacles) for e in settings.env_mix]
    assert shapes == [
        ("single_trefoil", None, None),
        ("position_exchange", 1, 2),
        ("position_exchange", 3, 2),
        ("random", 2, 2),
    ]
    none, _ = settings_from(compose_checked(["mix=none"], CONFIG_DIR, "train", TrainConfig, ("mix",)))
    assert none.env_mix == ()


def test_dagger_shrink_and_refine_reach_the_students_rollouts_and_validation(tmp_path):
    from experts.refinement import Refinement
    from primer_il.config import TrainConfig, settings_from
    from primer_il.dagger import DaggerRun
    from primer_il.overrides import compose_checked
    from primer_il.train import CONFIG_DIR

    for flag in (False, True):
        overrides = [f"dagger.shrink={flag}", f"dagger.refine={flag}"]
        cfg = compose_checked(overrides, CONFIG_DIR, "train", TrainConfig, ("mix",))
        settings, _ = settings_from(cfg)
        run = DaggerRun(settings, tmp_path / str(flag), executor=None)
        repairs = run._student().repairs
        assert repairs.shrink is flag
        assert repairs.refine == (Refinement() if flag else None)


def test_a_refit_fits_a_fresh_network_on_every_round_once(tiny_run, tmp_path):
    from primer_il import checkpoint
    from primer_il.dataset import ShardStore
    from primer_il.policy import PolicyConfig, StudentPolicy
    from primer_il.trainer import fit, labeled_tensors

    run = tmp_path / "run"
    shutil.copytree(tiny_run[0], run)
    args = (*TINY, "dagger.refit_epochs=2", f"hydra.run.dir={run}")
    proc = train_cli(*args, timeout=300)  # resumes the finished run: no round is flown again
    assert proc.returncode == 0, proc.stderr[-3000:]
    state = json.loads((run / "state.json").read_text())
    record = state["refit"]
    assert (record["rounds"], record["epochs"]) == (2, 2) and record["eval_episodes"] == 1.0
    checkpoint.verify(run / "refit.pt", record["checkpoint_sha256"])
    assert "refit: a fresh network on rounds 0..1" in (run / "train.log").read_text()
    refit = load_policy(run / "refit.pt")

    # What the docstring promises, computed here: the run's initial weights, round 0's input
    # normalization, every round's data, default_rng(seed) for the batches.
    config = OmegaConf.load(run / ".hydra" / "config.yaml")
    d = DaggerConfig(**OmegaConf.to_container(config.dagger))
    store = ShardStore(run / "shards")
    first = labeled_tensors(store.read(store.entries()[0]))
    torch.manual_seed(config.seed)
    fresh = StudentPolicy(PolicyConfig(**config.policy))
    fresh.fit_normalization(first["own"], torch.cat([first["obstacles"], first["agents"]], dim=1),
                            torch.cat([first["obstacles_mask"], first["agents_mask"]], dim=1))  # fmt: skip
    optimizer = torch.optim.Adam(fresh.parameters(), lr=d.lr, weight_decay=d.weight_decay)
    fit(fresh, optimizer, labeled_tensors(store.load()), 2, d.batch_size, d.alpha,
        np.random.default_rng(config.seed), None, d.mirror_prob, d.lr_at, d.pos_weight)  # fmt: skip
    for ours, theirs in zip(refit.parameters(), fresh.parameters(), strict=True):
        torch.testing.assert_close(ours, theirs)
    trained = load_policy(run / "policy.pt")  # DAgger's own network is another one
    assert any(not torch.equal(a, b) for a, b in zip(refit.parameters(), trained.parameters(), strict=True))

    # Resumed again, the finished fit is verified and kept, not done twice.
    before = (run / "refit.pt").read_bytes()
    assert train_cli(*args, timeout=300).returncode == 0
    assert (run / "refit.pt").read_bytes() == before
    assert json.loads((run / "state.json").read_text())["refit"] == record
