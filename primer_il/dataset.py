"""The aggregated DAgger dataset: one shard per round on disk, a manifest, and loading.

Layout under the run directory::

    shards/round_000.npz   every decision state of round 0 and its expert label
    shards/manifest.json   {"shards": [{"round": 0, "file": ..., "samples": ..., "bytes": ...,
                                         "sha256": ..., "stats": {...}}]}

A shard is written to a temporary file, flushed to disk and renamed into place; the manifest is
rewritten the same way afterwards, and it alone says which rounds are complete. A process killed
at any point therefore leaves either the old manifest (the round is redone, its partial file
replaced) or the new one, never a half shard. Reading checks a shard's size and SHA-256 against
the manifest and raises :class:`CorruptShardError` naming the file instead of training on bad
data. A shard also holds its own stats, so that :meth:`ShardStore.rebuild` can make the manifest
again from the files alone.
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

    The file is fsynced before the rename and the directory after it, so the new name survives a
    power cut too. ``point`` names the :func:`~primer_il.faults.kill_point` between writing and
    renaming.
    """
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    if point is not None:
        kill_point(point)
    os.replace(tmp, path)
    fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


#: The key under which a sealed JSON file holds the SHA-256 of the rest of its content.
SEAL = "_sha256"


def write_sealed_json(path: Path, value: dict) -> None:
    """Write ``value`` atomically with a checksum of its content, so that a changed byte that
    still parses (a digit of a loss, a round number) is found on reading (:func:`read_sealed_json`)."""
    value = {k: v for k, v in value.items() if k != SEAL}
    body = json.dumps(value, sort_keys=True)
    atomic_write_bytes(path, json.dumps({**value, SEAL: sha256(body.encode())}, indent=1).encode())


def read_sealed_json(path: Path) -> dict:
    """The content of a sealed JSON file; ``ValueError`` if it does not parse, is not an object, or
    does not match its checksum (a file written before the seal existed has none and is read as is)."""
    value = json.loads(path.read_text())
    if not isinstance(value, dict):
        raise ValueError("not a JSON object")
    seal = value.pop(SEAL, None)
    if seal is not None and seal != sha256(json.dumps(value, sort_keys=True).encode()):
        raise ValueError("it does not match its own checksum (changed after it was written)")
    return value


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
            entries = read_sealed_json(self.manifest_path)["shards"]
            for e in entries:
                int(e["round"]), str(e["file"]), int(e["samples"]), str(e["sha256"])
        except (ValueError, KeyError, TypeError) as exc:  # JSONDecodeError is a ValueError
            raise CorruptShardError(
                f"manifest {self.manifest_path} is unreadable ({type(exc).__name__}: {str(exc)[:80]})"
            ) from None
        return entries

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
        stats = {k: float(v) for k, v in (stats or {}).items()}
        buf = io.BytesIO()
        np.savez(buf, **{k: arrays[k] for k in FIELDS}, _stats=np.array(json.dumps(stats)))
        data = buf.getvalue()
        name = f"round_{round_index:03d}.npz"
        atomic_write_bytes(self.root / name, data, point="shard_write")
        kill_point("manifest_write")
        entry = _entry(round_index, name, sizes.pop(), data, stats)
        self._write_manifest(sorted([*self.entries(), entry], key=lambda e: e["round"]))
        return entry

    def _write_manifest(self, entries: list[dict]) -> None:
        write_sealed_json(self.manifest_path, {"shards": entries})

    def rebuild(self) -> tuple[list[dict], list[tuple[str, str]]]:
        """Write the manifest anew from the shard files on disk; returns its entries and the files
        left out, with why (unreadable, damaged: a zip's CRC fails, or not a shard)."""
        entries, skipped = [], []
        for path in sorted(self.root.glob("round_*.npz")):
            data = path.read_bytes()
            try:
                round_index = int(path.stem.split("_")[1])
                arrays, stats = _unpack(data)  # reading checks each member's CRC
                sizes = {len(a) for a in arrays.values()}
                if len(sizes) != 1:
                    raise ValueError(f"its arrays disagree on the sample count: {sizes}")
            except Exception as exc:
                skipped.append((path.name, f"{type(exc).__name__}: {str(exc)[:80]}"))
                continue
            entries.append(_entry(round_index, path.name, sizes.pop(), data, stats))
        self._write_manifest(entries)
        return entries, skipped

    def read(self, entry: dict) -> dict[str, np.ndarray]:
        """One shard's arrays, checked against its manifest entry."""
        path = self.root / entry["file"]
        try:
            data = path.read_bytes()
        except OSError as exc:
            raise CorruptShardError(f"shard {path} listed in the manifest cannot be read: {exc}") from None
        if "bytes" in entry and len(data) != entry["bytes"]:  # entries written since sizes are recorded
            raise CorruptShardError(
                f"shard {path} has {len(data)} bytes, {entry['bytes']} were written (truncated or replaced)"
            )
        if sha256(data) != entry["sha256"]:
            raise CorruptShardError(f"shard {path} does not match its manifest checksum (corrupted)")
        return _unpack(data)[0]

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


def _unpack(data: bytes) -> tuple[dict[str, np.ndarray], dict[str, float]]:
    """A shard file's arrays and its stats (none in shards written before they were kept)."""
    with np.load(io.BytesIO(data)) as npz:
        stats = json.loads(str(npz["_stats"])) if "_stats" in npz.files else {}
        return {k: npz[k] for k in FIELDS}, stats


def _entry(round_index: int, name: str, samples: int, data: bytes, stats: dict[str, float]) -> dict:
    entry = {
        "round": round_index,
        "file": name,
        "samples": samples,
        "bytes": len(data),
        "sha256": sha256(data),
    }
    if stats:
        entry["stats"] = stats
    return entry


def _pad_axis1(arr: np.ndarray, width: int) -> np.ndarray:
    pad = [(0, 0), (0, width - arr.shape[1])] + [(0, 0)] * (arr.ndim - 2)
    return np.pad(arr, pad)
