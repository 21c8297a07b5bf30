"""Helpers of the training CLI tests: the tiny settings, running the CLI, comparing two runs."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import torch

from primer_il.checkpoint import load_policy
from primer_il.curves import read_scalars
from primer_il.dataset import FIELDS, ShardStore

# mix=none: one drone per episode keeps the tiny runs small (the default mix labels 3-drone scenes).
# IPOPT's CPU-time budget (1 s per solve by default) and the label deadline are lifted: on a loaded
# machine a solve near the budget could time out in one run and not in the other, and the resume
# tests compare runs.
# torch_threads=1: with two threads a loaded machine can change the order of a reduction, and the
# weights of two runs differed in a few elements by 6e-5 (seen once, in CI beside a benchmark).
TINY = ["dagger=tiny", "mix=none", "executor=serial", "env.max_time=3", "eval_env.max_time=3",
        "dagger.eval_episodes=1", "expert.max_cpu_time=60", "expert.deadline=600",
        "torch_threads=1"]  # fmt: skip


def train_cli(*args: str, env: dict | None = None, **kwargs) -> subprocess.CompletedProcess:
    """``python -m primer_il.train ARGS`` in a subprocess, output captured."""
    return subprocess.run(
        [sys.executable, "-m", "primer_il.train", *args], capture_output=True, text=True, env=env, **kwargs
    )


def manifest(run: Path) -> list[dict]:
    return json.loads((run / "shards" / "manifest.json").read_text())["shards"]


def assert_same_run(run: Path, reference: Path) -> None:
    """Every round once, with the same samples and the same final policy as ``reference``.

    Only the measured solve times may differ.
    """
    assert [e["round"] for e in manifest(run)] == [e["round"] for e in manifest(reference)] == [0, 1]
    ours, theirs = ShardStore(run / "shards"), ShardStore(reference / "shards")
    for mine, ref in zip(ours.entries(), theirs.entries(), strict=True):
        a, b = ours.read(mine), theirs.read(ref)  # read() checks each shard's checksum
        for key in FIELDS:
            if key != "solve_time":
                np.testing.assert_allclose(a[key], b[key], atol=1e-6, err_msg=key)
    state = json.loads((run / "state.json").read_text())
    assert state["completed_rounds"] == 2 and [h["round"] for h in state["history"]] == [0, 1]
    a, b = load_policy(run / "policy.pt"), load_policy(reference / "policy.pt")
    for pa, pb in zip(a.parameters(), b.parameters(), strict=True):
        torch.testing.assert_close(pa, pb)
    # TensorBoard as if never killed: every tag at the reference's steps, none logged twice.
    ours_tb, theirs_tb = read_scalars(run / "tb"), read_scalars(reference / "tb")
    assert sorted(ours_tb) == sorted(theirs_tb)
    for tag, (steps, _) in theirs_tb.items():
        assert ours_tb[tag][0] == steps, (tag, ours_tb[tag][0], steps)
