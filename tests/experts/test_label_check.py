"""Tests of ``experts.label_check``: today's expert gives the labels recorded in
``tests/experts/data/labels_reference.npz`` (6 scenes per exchange, PARM and PARM*), and the
check fails when the costs or statuses move."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from experts import label_check
from experts.expert import Label

REFERENCE = Path(__file__).resolve().parent / "data" / "labels_reference.npz"


def test_todays_expert_gives_the_recorded_labels() -> None:
    results = label_check.compare(REFERENCE)
    assert len(results) == 4 and all(r.states == 6 for r in results)
    for r in results:
        assert r.ok, label_check.format_results(results)


def _edited(tmp_path: Path, edit) -> Path:
    data = dict(np.load(REFERENCE))
    edit(data)
    path = tmp_path / "edited.npz"
    np.savez(path, **data)
    return path


def test_costs_above_the_recorded_ones_by_more_than_the_tolerance_miss(tmp_path: Path) -> None:
    def cheaper_reference(data: dict) -> None:
        data["0/cost"] = data["0/cost"] / 1.05  # today's costs are then 5 % above

    results = label_check.compare(_edited(tmp_path, cheaper_reference), states=2)
    assert not results[0].ok and results[0].within == 0
    assert results[0].max_excess == pytest.approx(0.05, rel=1e-3)
    assert all(r.ok for r in results[1:])


def test_a_worse_status_misses_whatever_the_cost(monkeypatch: pytest.MonkeyPatch) -> None:
    class TimingOut:  # a labeler that finds nothing in time
        def solve(self, obs: dict) -> Label:
            return Label.failure("timeout", "deadline", time.perf_counter())

    monkeypatch.setattr(label_check, "expert_for", lambda variant, trajs: TimingOut())
    results = label_check.compare(REFERENCE, states=2)
    assert all(r.worse_status == (0, 1) and not r.ok for r in results)
    assert "DIFFERENT labels" in label_check.format_results(results)


def test_the_cli_records_and_compares(tmp_path: Path) -> None:
    path = tmp_path / "labels.npz"
    run = [sys.executable, "-m", "experts.label_check"]
    rec = subprocess.run(
        [*run, "record", str(path), "--scenes", "1"], capture_output=True, text=True, timeout=300
    )
    assert rec.returncode == 0, rec.stderr
    cmp_ = subprocess.run([*run, "compare", str(path)], capture_output=True, text=True, timeout=300)
    assert cmp_.returncode == 0, cmp_.stdout + cmp_.stderr
    assert "same labels" in cmp_.stdout
    missing = subprocess.run([*run, "compare", str(tmp_path / "none.npz")], capture_output=True, text=True)
    assert missing.returncode == 2 and "no recorded labels" in missing.stderr
