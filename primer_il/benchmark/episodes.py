"""The episode log of a benchmark run: one JSON line per finished episode, so a killed run resumes.

Each line is ``{"cell": KEY, "seed": SEED, "result": {...}}``, written and fsynced before the next
episode starts. On reopening, the complete lines are read back and the episodes they hold are not
flown again; a last line cut short by a kill is dropped (that episode is flown again) and the file
is truncated to the complete lines, so nothing is duplicated.
"""

from __future__ import annotations

import json
import os
from pathlib import Path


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
