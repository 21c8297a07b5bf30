"""The example scripts run end to end with tiny budgets (as subprocesses, the way users run them)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def _run(script: str, *args: str) -> str:
    out = subprocess.run(
        [sys.executable, str(EXAMPLES / script), *args],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=EXAMPLES.parent,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    return out.stdout


def test_torchrl_random_rollout() -> None:
    pytest.importorskip("torchrl")
    stdout = _run("torchrl_random_rollout.py", "--steps", "12", "--max-time", "0.5")
    assert "steps: 12  episodes ended: 2" in stdout
    for i in range(3):
        assert f"drone_{i}: reward" in stdout


def test_ppo_shared_writes_tensorboard_scalars(tmp_path: Path) -> None:
    pytest.importorskip("tensorboard")
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    logdir = tmp_path / "ppo"
    stdout = _run(
        "ppo_shared.py",
        "--total-steps",
        "256",
        "--num-steps",
        "128",
        "--max-time",
        "2",
        "--logdir",
        str(logdir),
    )
    assert "iteration 2/2" in stdout
    events = list(logdir.glob("events.out.tfevents.*"))
    assert len(events) == 1 and events[0].stat().st_size > 0
    acc = EventAccumulator(str(logdir))
    acc.Reload()
    tags = set(acc.Tags()["scalars"])
    for tag in ("charts/episodic_return", "losses/policy_loss", "losses/value_loss", "charts/SPS"):
        assert tag in tags, sorted(tags)
    # Every episode the script reports is in the event file, with its step and return.
    printed = [line.split() for line in stdout.splitlines() if "episodic_return" in line]
    returns = acc.Scalars("charts/episodic_return")
    assert len(printed) >= 1  # 2 s episodes: at least one ends in 256 steps of 0.1 s
    assert [e.step for e in returns] == [int(p[1].rstrip(":")) for p in printed]
    assert [e.value for e in returns] == pytest.approx([float(p[3].rstrip(",")) for p in printed], abs=0.01)
    assert all(e.step <= 256 for e in returns)
    assert len(acc.Scalars("losses/policy_loss")) == 2  # one update per rollout
