"""Crash recovery: a training run SIGKILLed at every named point, damaged files, a dying worker.

The kills use :mod:`primer_il.faults` (``PRIMER_KILL_AT``). Each resumed process counts its own
passes, so one run directory is killed again and again (the write points in round 0, the rollout
and labeling in round 1, where a resumed run has state to lose, then the final ``policy.pt``) and
must still end with exactly the data and the policy of the uninterrupted ``tiny_run``.
"""

import json
import os
import shutil
import signal
from pathlib import Path

import pytest
from training_runs import TINY, assert_same_run, manifest, train_cli

from primer_il import faults
from primer_il.checkpoint import verify
from primer_il.dataset import ShardStore

# (kill spec, the round it falls in, completed rounds that state.json must show afterwards)
KILLS = [
    ("shard_write:1", 0, 0),
    ("manifest_write:1", 0, 0),
    ("state_write:1", 0, 0),  # round 0's shard is listed: it is retrained, not re-flown
    ("rollout:5", 1, 1),
    ("labeling:1", 1, 1),  # round 1 flies the student alone: its states are labeled in one batch
    ("checkpoint_write:1", 1, 1),
    ("checkpoint_write:2", 1, 2),  # the second checkpoint write of that process is policy.pt
]


def _env(**extra: str) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("PRIMER_KILL")}
    return {**env, **extra}


def _completed(run: Path) -> int:
    path = run / "state.json"
    return json.loads(path.read_text())["completed_rounds"] if path.exists() else 0


def _assert_consistent(run: Path) -> None:
    """What a killed run left on disk is whole: listed shards and recorded checkpoints verify."""
    store = ShardStore(run / "shards")
    rounds = store.rounds()
    assert rounds == sorted(set(rounds)), f"a round is listed twice: {rounds}"
    for entry in store.entries():
        store.read(entry)
    if (run / "state.json").exists():
        for h in json.loads((run / "state.json").read_text())["history"]:
            verify(run / "checkpoints" / f"round_{h['round']:03d}.pt", h["checkpoint_sha256"])


def _one_line_error(proc, *named: str) -> None:
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 1, proc.stderr[-2000:]
    assert lines[-1].startswith("primer_il.train: error:") and all(n in lines[-1] for n in named), lines[-1]


def test_every_kill_point_is_exercised():
    assert {spec.split(":")[0] for spec, _, _ in KILLS} == set(faults.POINTS) - {"worker_label"}


def test_killed_at_every_point_the_run_ends_as_if_never_killed(tiny_run, tmp_path):
    reference, _ = tiny_run
    run = tmp_path / "run"
    for n, (spec, round_index, completed) in enumerate(KILLS):
        args = [*TINY, f"hydra.run.dir={run}"] if n == 0 else [f"resume={run}"]
        proc = train_cli(*args, env=_env(PRIMER_KILL_AT=spec), timeout=300)
        where = f"kill {n} ({spec} in round {round_index})"
        assert proc.returncode == -signal.SIGKILL, f"{where} did not fire: {proc.stderr[-2000:]}"
        assert _completed(run) == completed, where
        _assert_consistent(run)
        if spec == "state_write:1" and round_index == 0:
            _check_a_corrupted_shard_is_reported(run, tmp_path / "bad_shard")
        if spec == "rollout:5" and round_index == 1:
            _check_a_corrupted_checkpoint_is_reported(run, tmp_path / "bad_checkpoint")
    proc = train_cli(f"resume={run}", env=_env(), timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert_same_run(run, reference)


def _check_a_corrupted_shard_is_reported(run: Path, copy: Path) -> None:
    shutil.copytree(run, copy)
    shard = copy / "shards" / manifest(copy)[0]["file"]
    data = bytearray(shard.read_bytes())
    data[len(data) // 2] ^= 0xFF
    shard.write_bytes(bytes(data))
    _one_line_error(train_cli(f"resume={copy}", env=_env(), timeout=300), "round_000.npz", "checksum")


def _check_a_corrupted_checkpoint_is_reported(run: Path, copy: Path) -> None:
    shutil.copytree(run, copy)
    path = copy / "checkpoints" / "round_000.pt"
    path.write_bytes(path.read_bytes()[:-100])
    _one_line_error(train_cli(f"resume={copy}", env=_env(), timeout=300), "round_000.pt", "checksum")


def test_a_worker_dying_mid_label_loses_nothing(tiny_run, tmp_path):
    reference, _ = tiny_run
    run, flag = tmp_path / "run", tmp_path / "killed"
    proc = train_cli(
        *TINY, "executor=process", "executor.workers=2", f"hydra.run.dir={run}",
        env=_env(PRIMER_KILL_AT="worker_label:3", PRIMER_KILL_ONCE=str(flag)), timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert flag.exists(), "no worker was killed"
    assert_same_run(run, reference)  # process labels equal serial ones (test_executors)


def test_a_bad_kill_spec_is_named(monkeypatch):
    monkeypatch.setenv("PRIMER_KILL_AT", "nowhere:1")
    with pytest.raises(ValueError, match="nowhere"):
        faults.kill_point("rollout")
