"""Start a benchmark run directory with another run's expert episodes, so that only the student's
cells are flown (the experts are unchanged by a student's options).

    python docs/results/checks/s27/seed_run.py SOURCE_RUN_DIR NEW_RUN_DIR OVERRIDE...

OVERRIDE... are the benchmark command's own (``suite=paper_single companions=[...] ...``). The
expert episodes (every cell whose planner is not PRIMER) are copied only if what they depend on
besides the student is the same in both runs (the env, the cells, the experts' configs, the
seeds' settings), checked against SOURCE's ``flown_with.json``; then the command resumes NEW.
"""

import json
import sys
from pathlib import Path

from primer_il.benchmark.__main__ import compose_config
from primer_il.benchmark.config import settings
from primer_il.benchmark.episodes import flown_with

source, target, overrides = Path(sys.argv[1]), Path(sys.argv[2]), sys.argv[3:]
recorded = json.loads((source / "flown_with.json").read_text())
current = json.loads(json.dumps(flown_with(settings(compose_config(overrides)))))


def same(old, new) -> bool:
    """Equal, where a field added after ``old`` was recorded may be ``None`` in ``new`` (the
    fields added so, such as the experts' ``fov_y_deg``, keep the earlier behaviour at ``None``)."""
    if isinstance(old, dict) and isinstance(new, dict):
        keys = set(old) | {k for k, v in new.items() if v is not None}
        return all(same(old.get(k), new.get(k)) for k in keys)
    return old == new


for key in ("suite", "env", "cells", "env_config", "experts"):
    if not same(recorded[key], current[key]):
        raise SystemExit(f"{key} differs between {source} and this command: the expert episodes stay")
student_only = ("checkpoint", "precision", "companions", "clearance")
changed = sorted(
    k for k in set(recorded["settings"]) | set(current["settings"])
    if k not in student_only and recorded["settings"].get(k) != current["settings"].get(k)
)  # fmt: skip
if changed:
    raise SystemExit(f"suite settings {changed} differ: the expert episodes do not carry over")
target.mkdir(parents=True, exist_ok=False)
kept = [
    line
    for line in (source / "episodes.jsonl").read_text().splitlines()
    if "| PRIMER" not in json.loads(line)["cell"]
]
(target / "episodes.jsonl").write_text("".join(line + "\n" for line in kept))
print(f"{target}: {len(kept)} expert episodes from {source}")
