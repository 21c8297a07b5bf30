"""The episode log of a benchmark run: one JSON line per finished episode, so a killed run resumes.

Each line is ``{"cell": KEY, "seed": SEED, "result": {...}}``, written and fsynced before the next
episode starts. On reopening, the complete lines are read back and the episodes they hold are not
flown again; a last line cut short by a kill is dropped (that episode is flown again) and the file
is truncated to the complete lines, so nothing is duplicated.

A cell's key names the environment and the planner, not what they were flown with, so the run
directory also records that (:func:`flown_with`: the suite's settings, the whole env config its
fields give, the experts' configs, the student's checkpoint and its contents' hash, the
precision); a resume with other settings is refused rather than mixing episodes of two
configurations under one label. The code itself is not recorded: a resume after a change of code
that alters flights mixes them (fly such a change in a new ``run_dir``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

from primer_il.benchmark.config import env_kwargs, student_options
from primer_il.planners import expert_config

if TYPE_CHECKING:
    from primer_il.benchmark.config import SuiteSettings


#: Settings that do not change an episode: the seeds (a resume may fly more of them), what is
#: written, and ``quick`` (the settings it replaces are recorded themselves).
_NOT_FLOWN = ("seeds", "seed", "video", "quick", "publish")


def flown_with(s: SuiteSettings) -> dict[str, Any]:
    """What the episodes of a run depend on besides their cell key and seed (JSON-ready)."""
    from primer_il.checkpoint import PRETRAINED

    def digest(path: Path) -> str | None:
        return hashlib.sha256(path.read_bytes()).hexdigest() if path.is_file() else None

    path = Path(s.checkpoint) if s.checkpoint else PRETRAINED
    student = student_options(s)  # the companions and clearance flown, defaults resolved
    suite = {f.name: getattr(s, f.name) for f in dataclasses.fields(s) if f.name not in _NOT_FLOWN}
    return {
        "suite": s.name,
        "env": s.env,
        "cells": s.cells,
        "checkpoint": s.checkpoint or "shipped",
        "checkpoint_sha256": digest(path),
        # Named as given ("shipped": the planner's default), identified by their hashes.
        "companions": "shipped" if s.companions is None else list(s.companions),
        "companions_sha256": [digest(Path(c)) for c in student["companions"]],
        "clearance": student["clearance"],
        "precision": s.precision,
        "settings": json.loads(json.dumps(suite, default=dataclasses.asdict)),
        "env_config": env_kwargs(s.env),  # every field, the defaults included
        "experts": {name: dataclasses.asdict(expert_config(name)) for name in ("parm", "parm_star")},
    }


def check_flown_with(path: str | os.PathLike, current: dict[str, Any]) -> None:
    """Record ``current`` at ``path`` on a run's first start; on a resume, raise ``ValueError``
    naming the settings that differ from those recorded."""
    path = Path(path)
    current = json.loads(json.dumps(current))  # the form it is stored in (tuples become lists)
    if not path.exists():
        path.write_text(json.dumps(current, indent=1) + "\n", encoding="utf-8")
        return
    recorded = json.loads(path.read_text(encoding="utf-8"))
    changed = sorted(k for k in set(recorded) | set(current) if recorded.get(k) != current.get(k))
    if changed:
        raise ValueError(
            f"run_dir {str(path.parent)!r} was flown with other settings ({', '.join(changed)} differ "
            f"from {path.name}); resume it with the same ones or give a new run_dir"
        )


class EpisodeLog:
    """Append-only record of finished episodes, keyed by ``(cell, seed)``."""

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._done: dict[tuple[str, int], dict[str, float]] = {}
        if self.path.exists():
            self._recover()

    def _recover(self) -> None:
        raw = self.path.read_bytes()
        good = 0
        for line in raw.splitlines(keepends=True):
            if not line.endswith(b"\n"):
                break  # cut short by a kill: drop it
            try:
                entry = json.loads(line)
            except json.JSONDecodeError:
                break
            key = (str(entry["cell"]), int(entry["seed"]))
            if key in self._done:
                raise ValueError(f"{self.path}: episode {key} is recorded twice")
            self._done[key] = entry["result"]
            good += len(line)
        if good < len(raw):
            with open(self.path, "r+b") as fh:
                fh.truncate(good)

    def get(self, cell: str, seed: int) -> dict[str, float] | None:
        return self._done.get((cell, int(seed)))

    def add(self, cell: str, seed: int, result: dict[str, float]) -> None:
        key = (cell, int(seed))
        if key in self._done:
            raise ValueError(f"episode {key} is already recorded")
        line = json.dumps({"cell": cell, "seed": int(seed), "result": result}) + "\n"
        with open(self.path, "a", encoding="utf-8") as fh:
            fh.write(line)
            fh.flush()
            os.fsync(fh.fileno())
        self._done[key] = result

    def __len__(self) -> int:
        return len(self._done)
