"""Every command-line tool answers ``--help`` (exit 0, no traceback, its own options only), and the
Hydra flags reach ``primer_il.train``.

The tools run as users run them, in subprocesses from a directory outside the repository, all at
once (each spends most of its time importing torch).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

#: Each tool, and a phrase its help must hold.
TOOLS = {
    "primer_il.train": "Config groups: env",
    "primer_il.evaluate": "planner (group): parm, parm_star, primer",
    "primer_il.benchmark": "suite (group): paper_multi, paper_single, scale, speed",
    "primer_il.export": "format",
    "primer_il.compare": "usage:",
    "primer_il.regret": "usage:",
    "primer_il.checkpoint": "--companion",
    "primer_il.bench": "usage:",
    "experts.bench": "--scenes",
    "primer_env.bench": "usage:",
    "primer_env.safety": "--episodes",
    "primer_env.soak": "--episodes",
    "primer_env.rollout": "--snapshot",
}
#: Groups of other tools that a tool's help must not offer.
FOREIGN = {"primer_il.train": ("benchmark/suite", "planner"), "primer_il.evaluate": ("dagger", "suite")}


def _run_all(commands: dict[str, list[str]], cwd: Path) -> dict[str, subprocess.CompletedProcess]:
    started = {
        name: subprocess.Popen(
            [sys.executable, "-m", *args], cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        for name, args in commands.items()
    }
    done = {}
    for name, proc in started.items():
        out, err = proc.communicate(timeout=300)
        done[name] = subprocess.CompletedProcess(proc.args, proc.returncode, out, err)
    return done


@pytest.fixture(scope="module")
def helps(tmp_path_factory) -> dict[str, subprocess.CompletedProcess]:
    return _run_all({tool: [tool, "--help"] for tool in TOOLS}, tmp_path_factory.mktemp("elsewhere"))


@pytest.mark.parametrize("tool", sorted(TOOLS))
def test_help_exits_0_without_a_traceback(helps, tool):
    proc = helps[tool]
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "Traceback" not in proc.stdout + proc.stderr
    assert TOOLS[tool] in proc.stdout, proc.stdout[:2000]


@pytest.mark.parametrize("tool", sorted(FOREIGN))
def test_help_lists_only_the_tools_own_groups(helps, tool):
    for group in FOREIGN[tool]:
        assert f"{group} (group)" not in helps[tool].stdout and f"{group}:" not in helps[tool].stdout


def test_hydras_flags_pass_through_the_training_cli(tmp_path):
    runs = _run_all(
        {
            "cfg job": ["primer_il.train", "--cfg", "job", "dagger=tiny"],
            "cfg=job": ["primer_il.train", "--cfg=job", "dagger.rounds=3"],
            "info": ["primer_il.train", "--info", "defaults"],
            "evaluate cfg job": ["primer_il.evaluate", "--cfg", "job", "planner=parm"],
        },
        tmp_path,
    )
    for name, proc in runs.items():
        assert proc.returncode == 0 and "Traceback" not in proc.stderr, (name, proc.stderr[-2000:])
    assert "rounds: 2" in runs["cfg job"].stdout  # dagger=tiny's
    assert "rounds: 3" in runs["cfg=job"].stdout
    assert "dagger/default" in runs["info"].stdout
    assert "name: parm\n" in runs["evaluate cfg job"].stdout
    assert not list(tmp_path.iterdir()), "printing a config wrote files"
