"""Every command-line tool answers ``--help`` (exit 0, no traceback, its own options only), and the
Hydra flags reach ``primer_il.train``.

The tools that compose a Hydra config run as users run them, in subprocesses from a directory
outside the repository, all at once (each spends most of its time importing torch); the argparse
tools run as ``python -m`` runs them, through ``runpy``, in this process.
"""

from __future__ import annotations

import runpy
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

#: The tools that compose a config from configs/, and a phrase their help must hold.
COMPOSING = {
    "primer_il.train": "Config groups: env",
    "primer_il.evaluate": "planner (group): parm, parm_star, primer",
    "primer_il.benchmark": "suite (group): paper_multi, paper_single, scale, speed",
    "primer_il.export": "format",
}
#: The argparse tools.
ARGPARSE = {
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
    return _run_all({tool: [tool, "--help"] for tool in COMPOSING}, tmp_path_factory.mktemp("elsewhere"))


@pytest.mark.parametrize("tool", sorted(COMPOSING))
def test_help_exits_0_without_a_traceback(helps, tool):
    proc = helps[tool]
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "Traceback" not in proc.stdout + proc.stderr
    assert COMPOSING[tool] in proc.stdout, proc.stdout[:2000]


@pytest.mark.parametrize("tool", sorted(ARGPARSE))
def test_an_argparse_tools_help_exits_0(tool, monkeypatch, capsys):
    monkeypatch.setattr(sys, "argv", [tool, "--help"])
    with pytest.raises(SystemExit) as stop, warnings.catch_warnings():
        # runpy warns when the module was imported before (by another test): harmless here.
        warnings.simplefilter("ignore", RuntimeWarning)
        runpy.run_module(tool, run_name="__main__", alter_sys=True)
    assert stop.value.code in (0, None)
    assert ARGPARSE[tool] in capsys.readouterr().out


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
