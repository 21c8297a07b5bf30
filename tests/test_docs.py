"""The README and docs/ as a user meets them: short, linked, free of run labels, and runnable.

The README's Python blocks run as written, each in a fresh interpreter from the repository root.
Its shell commands are checked without their full cost: every ``python -m primer_il.train`` line
composes its config through the real CLI (``--cfg=job``), every ``evaluate`` and ``benchmark``
line through the same composition and validation their CLIs run, and every other command names a
module, script, Make target or executable that exists.
"""

from __future__ import annotations

import importlib.util
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
DOCS = ROOT / "docs"

#: Session and run labels (an ``s`` and two digits, perhaps a letter, or ``mix`` and a digit, as a
#: word or after ``_``): names of a lab notebook's entries, which mean nothing to a user. History
#: belongs in git and docs/results/HISTORY.md.
LABEL = re.compile(r"\bs\d{2}[a-z]?\b|_s\d{2}\b|\bmix\d+\b")
#: Where labels must not appear: package code, configs, tests, examples, the README, the docs.
SCANNED = ("primer_env", "experts", "primer_il", "configs", "tests", "examples", "docs")
SUFFIXES = {".py", ".yaml", ".md", ".toml", ".json"}

_BLOCK = re.compile(r"^```(\w*)\n(.*?)^```", re.S | re.M)
_LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")


def _blocks(lang: str) -> list[str]:
    return [body for kind, body in _BLOCK.findall(README.read_text()) if kind == lang]


def _commands() -> list[list[str]]:
    """Every command of the README's bash blocks, split as a shell would, comments dropped."""
    lines = [line for body in _blocks("bash") for line in body.splitlines()]
    return [shlex.split(line, comments=True) for line in lines if line.strip()]


def _scanned_files() -> list[Path]:
    files = [README, ROOT / "pyproject.toml", ROOT / "Makefile"]
    for top in SCANNED:
        files += [p for p in (ROOT / top).rglob("*") if p.suffix in SUFFIXES and p.is_file()]
    return files


def test_the_label_pattern_catches_labels_and_spares_ordinary_text() -> None:
    # Built from pieces, so that this file holds no label for a grep of the repository to find.
    for head, tail in (("run s", "27"), ("runs/mix", "6/policy.pt"), ("default_s", "12"), ("speed/s", "30b")):
        assert LABEL.search(head + tail), head + tail
    for plain in ("seeds 3,000,000,000", "1.5 s", "s1 and s2", "mixture", "sx/6", "runs/2026-12-13/18-51-39"):
        assert not LABEL.search(plain), plain


def test_no_session_or_run_labels_in_code_configs_readme_or_docs() -> None:
    hits = [
        f"{path.relative_to(ROOT)}:{n}: {line.strip()[:80]}"
        for path in _scanned_files()
        for n, line in enumerate(path.read_text(errors="replace").splitlines(), 1)
        if LABEL.search(line)
    ]
    assert not hits, "run labels found:\n" + "\n".join(hits)


def test_the_readme_is_a_short_guide() -> None:
    assert len(README.read_text().splitlines()) <= 250


def test_every_doc_page_is_linked_and_every_relative_link_resolves() -> None:
    pages = {README.resolve()} | {p.resolve() for p in DOCS.rglob("*.md")}
    reached, todo, broken = {README.resolve()}, [README.resolve()], []
    while todo:
        page = todo.pop()
        for target in _LINK.findall(page.read_text()):
            if "://" in target:
                continue
            path = (page.parent / target).resolve()
            if not path.exists():
                broken.append(f"{page.relative_to(ROOT)} -> {target}")
            elif path.suffix == ".md" and path not in reached:
                reached.add(path)
                todo.append(path)
    assert not broken, "broken links:\n" + "\n".join(broken)
    assert pages <= reached, "pages no link leads to: " + ", ".join(
        str(p.relative_to(ROOT)) for p in sorted(pages - reached)
    )


def test_the_docs_stay_small() -> None:
    size = sum(p.stat().st_size for p in DOCS.rglob("*") if p.is_file())
    assert size < 5_000_000, f"docs/ holds {size / 1e6:.1f} MB"


@pytest.mark.parametrize("index", range(len(_blocks("python"))))
def test_readme_python_block_runs_as_written(index: int) -> None:
    code = _blocks("python")[index]
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, f"block {index}:\n{code}\n{out.stderr[-3000:]}"


def test_readme_train_commands_compose_through_the_cli() -> None:
    trains = [c[3:] for c in _commands() if c[:3] == ["python", "-m", "primer_il.train"]]
    assert trains, "the README shows no training command"
    for args in trains:
        out = subprocess.run(
            [sys.executable, "-m", "primer_il.train", *args, "--cfg=job"],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert out.returncode == 0 and "dagger:" in out.stdout, f"{args}: {out.stderr[-2000:]}"


def test_readme_evaluate_and_benchmark_commands_are_valid_settings() -> None:
    from primer_il.benchmark.__main__ import compose_config
    from primer_il.benchmark.config import settings
    from primer_il.evaluate import config_from_args

    checked = 0
    for command in _commands():
        if command[:3] == ["python", "-m", "primer_il.evaluate"]:
            config_from_args(command[3:])
            checked += 1
        elif command[:3] == ["python", "-m", "primer_il.benchmark"]:
            settings(compose_config(command[3:]))
            checked += 1
    assert checked >= 3


def test_every_other_readme_command_names_something_that_exists() -> None:
    targets = set(re.findall(r"^([a-z]+):", (ROOT / "Makefile").read_text(), re.M))
    for command in _commands():
        program, *args = command
        if program == "make":
            assert set(args) <= targets, command
        elif program == "python" and args[0] == "-m":
            assert importlib.util.find_spec(args[1]) is not None, command
        elif program == "python":
            assert (ROOT / args[0]).is_file(), command
        else:
            venv_bin = str(Path(sys.executable).parent)
            assert shutil.which(program) or shutil.which(program, path=venv_bin), command
