"""The aggregated DAgger dataset: one shard per round on disk, a manifest, and loading.

Layout under the run directory::

    shards/round_000.npz   every decision state of round 0 and its expert label
    shards/manifest.json   {"shards": [{"round": 0, "file": ..., "samples": ..., "sha256": ...}]}

A shard is written to a temporary file, flushed to disk and renamed into place; the manifest is
rewritten the same way afterwards, and it alone says which rounds are complete. A process killed
at any point therefore leaves either the old manifest (the round is redone, its partial file
replaced) or the new one, never a half shard. Loading checks every shard's SHA-256 against the
manifest and raises :class:`CorruptShardError` naming the file instead of training on bad data.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
from pathlib import Path

import numpy as np

from primer_il.faults import kill_point

#: Arrays of a shard; the leading axis is the sample.
FIELDS = (
    "own", "obstacles", "obstacles_mask", "agents", "agents_mask",  # the observation
    "expert_actions", "expert_mask", "expert_costs",  # up to J solutions, best first
    "status", "solve_time",  # label status code (STATUSES index) and wall time (s)
)  # fmt: skip
_SLOT_FIELDS = {"obstacles": "obstacles_mask", "agents": "agents_mask"}


class CorruptShardError(RuntimeError):
    """A shard is missing, unreadable or does not match its manifest checksum."""


def atomic_write_bytes(path: Path, data: bytes, point: str | None = None) -> None:
    """Write ``data`` to ``path`` so that readers see the old file or the new one, never a mix.

    ``point`` names the :func:`~primer_il.faults.kill_point` between writing and renaming.
    """
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    if point is not None:
        kill_point(point)
    os.replace(tmp, path)


def sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


class ShardStore:
    """Round shards of one run (see the module docstring)."""

    def __init__(self, root: str | os.PathLike) -> None:
        self.root = Path(root)
        self.root.mkdir(parents=True, exist_ok=True)
        self.manifest_path = self.root / "manifest.json"

    def entries(self) -> list[dict]:
        """The manifest's shard entries, by round."""
        if not self.manifest_path.exists():
            return []
        try:
            return json.loads(self.manifest_path.read_text())["shards"]
        except (json.JSONDecodeError, KeyError) as exc:
            raise CorruptShardError(f"manifest {self.manifest_path} is unreadable: {exc}") from None

    def rounds(self) -> list[int]:
        return [e["round"] for e in self.entries()]

    def write(
        self, round_index: int, arrays: dict[str, np.ndarray], stats: dict[str, float] | None = None
    ) -> dict:
        """Store round ``round_index``'s samples (and ``stats``, numbers about how they were
        collected, kept in the manifest entry); returns its manifest entry."""
        missing = [k for k in FIELDS if k not in arrays]
        if missing:
            raise ValueError(f"shard arrays lack {missing}")
        sizes = {len(arrays[k]) for k in FIELDS}
        if len(sizes) != 1:
            raise ValueError(f"shard arrays disagree on the sample count: {sizes}")
        if round_index in self.rounds():
            raise ValueError(f"round {round_index} already has a shard; rounds are written once")
        buf = io.BytesIO()
        np.savez(buf, **{k: arrays[k] for k in FIELDS})
        data = buf.getvalue()
        name = f"round_{round_index:03d}.npz"
        atomic_write_bytes(self.root / name, data, point="shard_write")
        kill_point("manifest_write")
        entry = {"round": round_index, "file": name, "samples": sizes.pop(), "sha256": sha256(data)}
        if stats:
            entry["stats"] = {k: float(v) for k, v in stats.items()}
        entries = sorted([*self.entries(), entry], key=lambda e: e["round"])
        atomic_write_bytes(self.manifest_path, json.dumps({"shards": entries}, indent=1).encode())
        return entry

    def read(self, entry: dict) -> dict[str, np.ndarray]:
        """One shard's arrays, checked against its manifest entry."""
        path = self.root / entry["file"]
        try:
            data = path.read_bytes()
        except OSError as exc:
            raise CorruptShardError(f"shard {path} listed in the manifest cannot be read: {exc}") from None
        if sha256(data) != entry["sha256"]:
            raise CorruptShardError(f"shard {path} does not match its manifest checksum (corrupted)")
        with np.load(io.BytesIO(data)) as npz:
            return {k: npz[k] for k in FIELDS}

    def load(self) -> dict[str, np.ndarray]:
        """Every complete round's samples concatenated (slot sets zero-padded to the widest)."""
        shards = [self.read(e) for e in self.entries()]
        if not shards:
            raise ValueError(f"no shards in {self.root}")
        out = {}
        for key in FIELDS:
            parts = [s[key] for s in shards]
            if key in _SLOT_FIELDS or key in _SLOT_FIELDS.values():
                width = max(p.shape[1] for p in parts)
                parts = [_pad_axis1(p, width) for p in parts]
            out[key] = np.concatenate(parts)
        return out


def _pad_axis1(arr: np.ndarray, width: int) -> np.ndarray:
    pad = [(0, 0), (0, width - arr.shape[1])] + [(0, 0)] * (arr.ndim - 2)
    return np.pad(arr, pad)
