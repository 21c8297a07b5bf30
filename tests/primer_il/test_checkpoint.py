"""Shipping a policy: half precision by default, the measured weights with ``half=False``."""

import json

import pytest
import torch

from primer_il import checkpoint
from primer_il.policy import StudentPolicy


@pytest.fixture
def shipped(tmp_path, monkeypatch):
    """The package's two shipped files, redirected into ``tmp_path`` (the real ones stay)."""
    policy, companion = tmp_path / "primer.pt", tmp_path / "companion.pt"
    monkeypatch.setattr(checkpoint, "PRETRAINED", policy)
    monkeypatch.setattr(checkpoint, "PRETRAINED_COMPANION", companion)
    torch.manual_seed(0)
    source = tmp_path / "run" / "refit.pt"
    checkpoint.save(source, StudentPolicy())
    return source, policy, companion


def test_a_companion_shipped_in_float32_keeps_its_weights_exactly(shipped):
    source, _, companion = shipped
    out = checkpoint.ship(source, "a note", target=companion, half=False)
    assert out == companion
    theirs = checkpoint.load_policy(source).state_dict()
    ours = checkpoint.load_policy(companion).state_dict()
    assert all(torch.equal(ours[k], theirs[k]) for k in theirs)
    info = json.loads(companion.with_suffix(".json").read_text())
    assert info["precision"] == "float32" and info["note"] == "a note" and info["source"] == str(source)


def test_half_precision_rounds_the_weights_and_an_unknown_target_is_refused(shipped, tmp_path):
    source, policy, _ = shipped
    checkpoint.ship(source)  # the policy, in half precision
    theirs = checkpoint.load_policy(source).state_dict()
    ours = checkpoint.load_policy(policy).state_dict()
    assert any(not torch.equal(ours[k], theirs[k]) for k in theirs)
    assert all(torch.equal(ours[k], theirs[k].half().float()) for k in theirs)
    assert json.loads(policy.with_suffix(".json").read_text())["precision"] == "float16"
    with pytest.raises(ValueError, match="target must be PRETRAINED or PRETRAINED_COMPANION"):
        checkpoint.ship(source, target=tmp_path / "elsewhere.pt")


def test_the_cli_names_an_unknown_option_and_ships_nothing(tmp_path):
    import subprocess
    import sys

    proc = subprocess.run(
        [sys.executable, "-m", "primer_il.checkpoint", "--fp16", str(tmp_path / "policy.pt")],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert proc.returncode != 0
    assert "unrecognized arguments: --fp16" in proc.stderr and "usage:" in proc.stderr
