"""The package as a user installs it: a wheel, in a fresh virtual environment, run from elsewhere.

The wheel is built from this checkout and installed without its dependencies into a new venv
whose only other import path is the test interpreter's site-packages (for torch, casadi and the
rest: a second multi-GB download would prove nothing about this package). Every command then runs
from an empty temporary directory, so nothing can come from the checkout: the configs, the
shipped weights and every module must come from the wheel.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("primer_env", "experts", "primer_il")

pytestmark = pytest.mark.slow


def _tracked_copy(dest: Path) -> Path:
    """The checkout's files that git tracks or would add, copied: the wheel is built from them
    alone (as from a fresh clone), and a build directory there collides with nothing."""
    files = subprocess.run(
        ["git", "ls-files", "--cached", "--others", "--exclude-standard"],
        cwd=ROOT, check=True, capture_output=True, text=True,
    ).stdout.split("\n")  # fmt: skip
    for name in filter(None, files):
        if (ROOT / name).is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, dest / name)
    return dest


def _install(base: Path) -> tuple[Path, Path]:
    """Build the wheel and install it into a new venv; returns (wheel, the venv's python)."""
    source = _tracked_copy(base / "source")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", base, source],
        check=True, capture_output=True, timeout=300,
    )  # fmt: skip
    (wheel,) = base.glob("primer-*.whl")
    venv = base / "venv"
    subprocess.run([sys.executable, "-m", "venv", venv], check=True, capture_output=True, timeout=300)
    python = venv / "bin" / "python"
    purelib = subprocess.run(
        [python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        check=True, capture_output=True, text=True,
    ).stdout.strip()  # fmt: skip
    # The dependencies from the test interpreter's site-packages: a path line in a .pth file adds
    # the directory but runs none of its own .pth files, so this checkout's editable install
    # (a finder registered by such a file) stays out.
    Path(purelib, "dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run(
        [python, "-m", "pip", "install", "--no-deps", "--no-index", "-q", wheel],
        check=True, capture_output=True, timeout=300,
    )  # fmt: skip
    return wheel, python


def _run(python: Path, cwd: Path, *args: str, timeout: float = 300) -> str:
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    proc = subprocess.run([python, *args], cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env)
    assert proc.returncode == 0, f"{args}:\n{proc.stdout[-2000:]}\n{proc.stderr[-3000:]}"
    assert "Traceback" not in proc.stderr, proc.stderr[-3000:]
    return proc.stdout


def test_an_installed_wheel_works_from_another_directory(tmp_path):
    """One test, not several: each would build and install its own wheel under pytest-xdist."""
    wheel, python = _install(tmp_path)
    names = set(zipfile.ZipFile(wheel).namelist())
    wanted = {str(p.relative_to(ROOT)) for package in PACKAGES for p in (ROOT / package).rglob("*.py")}
    configs = ROOT / "configs"
    wanted |= {f"primer_il/configs/{p.relative_to(configs)}" for p in configs.rglob("*.yaml")}
    wanted |= {
        f"primer_il/pretrained/{n}" for n in ("primer.pt", "primer.json", "companion.pt", "companion.json")
    }
    assert not wanted - names, f"missing from the wheel: {sorted(wanted - names)}"

    cwd = tmp_path / "elsewhere"
    cwd.mkdir()
    where = _run(python, cwd, "-c", "import primer_env, experts, primer_il; print(primer_il.__file__)")
    assert "site-packages" in where and str(ROOT) not in where, where

    # The configs from the wheel: train's here, evaluate's and the benchmark's in their runs below.
    assert "Config groups" in _run(python, cwd, "-m", "primer_il.train", "--help")
    assert "dagger:" in _run(python, cwd, "-m", "primer_il.train", "--cfg", "job")

    code = (
        "from primer_il.planners import build_planner\n"
        "from primer_il.checkpoint import load_policy\n"
        "print(*[type(build_planner(n)).__name__ for n in ('parm', 'parm_star', 'primer')])\n"
        "print(load_policy().config.num_candidates)\n"
    )
    assert _run(python, cwd, "-c", code).split() == ["ExpertPlanner", "ExpertPlanner", "StudentPlanner", "6"]

    tiny = ["dagger=tiny", "dagger.rounds=1", "dagger.episodes_per_round=1", "mix=none", "executor=serial",
            "env.max_time=2", "dagger.eval_episodes=0", "hydra.run.dir=runs/tiny"]  # fmt: skip
    _run(python, cwd, "-m", "primer_il.train", *tiny, timeout=600)
    assert (cwd / "runs" / "tiny" / "policy.pt").is_file()
    _run(python, cwd, "-m", "primer_il.evaluate", "planner.checkpoint=runs/tiny/policy.pt", "episodes=1",
         "env.max_time=1", "output=runs/eval.json")  # fmt: skip
    assert json.loads((cwd / "runs" / "eval.json").read_text())["summary"]["episodes"] == 1
    out = _run(python, cwd, "-m", "primer_il.benchmark", "suite=paper_single", "quick=true",
               "suite.env.max_time=1", "run_dir=runs/bench", timeout=600)  # fmt: skip
    assert (cwd / "runs" / "bench" / "results.md").is_file() and "docs/results" not in out
    assert sorted(p.name for p in cwd.iterdir()) == ["runs"], "a CLI wrote outside runs/"
