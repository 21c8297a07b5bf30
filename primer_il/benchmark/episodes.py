"""The episode log of a benchmark run: one JSON line per finished episode, so a killed run resumes.

Each line is ``{"cell": KEY, "seed": SEED, "result": {...}, "crc": CRC}``, written and fsynced
before the next episode starts; ``crc`` is the CRC-32 of the rest of the line, so that a changed
byte that still parses (a digit of a result) is found. On reopening, every valid line is read
back and its episode is not flown again.
A line that is not a whole, valid record (cut short by a kill, or damaged) is skipped and reported
(:attr:`EpisodeLog.skipped`), and its episode is flown again; the file itself is never rewritten:
the next record starts on a new line, so a torn last line stays a line of its own. An episode
recorded twice is refused, as two records of one episode cannot both be right.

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
import zlib
from pathlib import Path
from typing import TYPE_CHECKING, Any

from primer_il.benchmark.config import env_kwargs, student_options
from primer_il.dataset import atomic_write_bytes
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
        atomic_write_bytes(path, (json.dumps(current, indent=1) + "\n").encode())
        return
    try:
        recorded = json.loads(path.read_text(encoding="utf-8"))
    except ValueError as exc:
        raise ValueError(
            f"{path} is unreadable ({exc}): the run's settings are unknown, so its episodes cannot be "
            "resumed; give a new run_dir"
        ) from None
    changed = sorted(k for k in set(recorded) | set(current) if recorded.get(k) != current.get(k))
    if changed:
        raise ValueError(
            f"run_dir {str(path.parent)!r} was flown with other settings ({', '.join(changed)} differ "
            f"from {path.name}); resume it with the same ones or give a new run_dir"
        )


class EpisodeLog:
    """Append-only record of finished episodes, keyed by ``(cell, seed)``.

    ``skipped`` lists the lines that could not be read back, as ``(line number, reason)``.
    """

    def __init__(self, path: str | os.PathLike) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._done: dict[tuple[str, int], dict[str, float]] = {}
        self.skipped: list[tuple[int, str]] = []
        self._torn = False  # the file does not end with a newline
        if self.path.exists():
            self._recover()

    def _recover(self) -> None:
        raw = self.path.read_bytes()
        self._torn = bool(raw) and not raw.endswith(b"\n")
        for number, line in enumerate(raw.splitlines(), start=1):
            if not line.strip():  # never written: a damaged line
                self.skipped.append((number, "an empty line"))
                continue
            try:
                entry = json.loads(line)
                key = (str(entry["cell"]), int(entry["seed"]))
                result = entry["result"]
                if not isinstance(result, dict):
                    raise TypeError("result is not an object")
                crc = entry.pop("crc", None)  # lines written before the checksum have none
                if crc is not None and crc != _crc(entry):
                    raise ValueError("the line does not match its CRC-32 (changed after it was written)")
            except (ValueError, KeyError, TypeError) as exc:  # JSONDecodeError is a ValueError
                self.skipped.append((number, f"{type(exc).__name__}: {exc}"[:120]))
                continue
            if key in self._done:
                raise ValueError(
                    f"{self.path}: episode {key} is recorded twice (line {number}); the log is not one "
                    "run's: resume it after removing one of them, or give a new run_dir"
                )
            self._done[key] = result

    def report(self) -> str:
        """One line on the skipped lines ('' when there are none)."""
        if not self.skipped:
            return ""
        shown = "; ".join(f"line {n}: {why}" for n, why in self.skipped[:3])
        more = f" and {len(self.skipped) - 3} more" if len(self.skipped) > 3 else ""
        return (
            f"{self.path}: skipped {len(self.skipped)} unreadable line(s) ({shown}{more}); "
            f"{len(self._done)} episodes kept, the skipped ones are flown again"
        )

    def get(self, cell: str, seed: int) -> dict[str, float] | None:
        return self._done.get((cell, int(seed)))

    def add(self, cell: str, seed: int, result: dict[str, float]) -> None:
        key = (cell, int(seed))
        if key in self._done:
            raise ValueError(f"episode {key} is already recorded")
        entry = {"cell": cell, "seed": int(seed), "result": result}
        line = json.dumps({**entry, "crc": _crc(entry)}) + "\n"
        if self._torn:  # a line cut short by a kill: end it, so that this record is whole
            line = "\n" + line
            self._torn = False
        with open(self.path, "a", encoding="utf-8") as fh:
            fh.write(line)
            fh.flush()
            os.fsync(fh.fileno())
        self._done[key] = result

    def __len__(self) -> int:
        return len(self._done)


def _crc(entry: dict) -> int:
    return zlib.crc32(json.dumps(entry, sort_keys=True).encode())
