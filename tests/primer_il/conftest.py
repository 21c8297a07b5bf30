"""The tiny training run shared by the CLI and crash-recovery tests."""

import time

import pytest
from training_runs import TINY, train_cli


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory):
    """An uninterrupted tiny run: ``(run directory, seconds it took)``."""
    run = tmp_path_factory.mktemp("train") / "run"
    started = time.perf_counter()
    proc = train_cli(*TINY, f"hydra.run.dir={run}", timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return run, time.perf_counter() - started
