"""The tiny training run shared by the CLI and crash-recovery tests."""

import os
import time

import pytest
from filelock import FileLock
from training_runs import TINY, train_cli


@pytest.fixture(scope="session")
def tiny_run(tmp_path_factory):
    """An uninterrupted tiny run: ``(run directory, seconds it took)``. Made once for the whole
    session, pytest-xdist's workers included (the first one makes it under a lock, the others read
    it); the tests only read it, or copy it before they change anything."""
    base = tmp_path_factory.getbasetemp()
    shared = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base  # the session's own
    run, took = shared / "tiny_run" / "run", shared / "tiny_run" / "seconds"
    with FileLock(str(shared / "tiny_run.lock")):
        if not took.exists():
            started = time.perf_counter()
            proc = train_cli(*TINY, f"hydra.run.dir={run}", timeout=300)
            assert proc.returncode == 0, proc.stderr[-3000:]
            took.write_text(f"{time.perf_counter() - started:.3f}")
    return run, float(took.read_text())
