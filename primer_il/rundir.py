"""A training run directory, checked whole before any work starts (docs/training.md#resuming).

A run writes ``state.json`` as it starts, before any shard or checkpoint, so a directory with a
run's files and no ``state.json`` is a damaged one, not a new one. On every start
:func:`open_run` checks, in this order, and stops at the first fault with
:class:`DamagedRunError`, a one-line message naming the file and what can be done:

- ``state.json`` parses, matches its own checksum and is a run's record (rounds, history,
  checkpoint checksums), and the run was started with the settings given now (a directory holds
  one run, never two mixed);
- the shard manifest lists exactly the data of the complete rounds (and perhaps the shard of the
  round in progress), each shard on disk with the size and SHA-256 recorded when it was written,
  and the samples add up to what each round recorded it trained on;
- every complete round's checkpoint matches the checksum recorded when it was written.

A missing or unreadable manifest can be rebuilt from the shards on disk (``rebuild_manifest``):
each shard is read whole (a damaged zip fails its CRC), and the rebuilt manifest must still hold
every complete round. Nothing else is repaired: lost data are never replaced by new data under the
same run, and a run is never restarted over its own checkpoints.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from primer_il import checkpoint
from primer_il.dataset import CorruptShardError, ShardStore, read_sealed_json, write_sealed_json

STATE = "state.json"
#: Settings a resumed run may change: where it trains, how many rounds it runs in all, and the
#: refit after the last round; none alters the data or the weights of the rounds it holds.
MAY_CHANGE = ("device", "dagger.rounds", "dagger.refit_epochs")
FRESH = "start afresh in another directory (hydra.run.dir=NEW_DIR)"


class DamagedRunError(RuntimeError):
    """A run directory that cannot be continued exactly (the message names the file and the way out)."""


def checkpoint_path(out: Path, round_index: int) -> Path:
    return out / "checkpoints" / f"round_{round_index:03d}.pt"


def open_run(out: Path, store: ShardStore, config: dict[str, Any], rebuild_manifest: bool = False) -> dict:
    """The run state of ``out`` after every check above; a new run's first ``state.json`` is written.

    ``config`` is the run's settings as JSON-ready data (recorded on the first start, compared on
    every later one). Returns the state; raises :class:`DamagedRunError`.
    """
    path = out / STATE
    if not path.exists():
        found = _run_files(out, store)
        if found:
            raise DamagedRunError(
                f"{path} is missing, but {out} holds a run ({', '.join(found)}): its progress is unknown, "
                f"and starting over would overwrite its checkpoints; restore {STATE}, or {FRESH}"
            )
        if rebuild_manifest:
            raise DamagedRunError(f"rebuild_manifest=true needs a run to rebuild; {out} holds none")
        state = {"completed_rounds": 0, "step": 0, "history": [], "config": config}
        write_sealed_json(path, state)
        return state
    state = _read_state(path)
    _check_config(path, state, config)
    done = state["completed_rounds"]
    entries = _rebuild(store) if rebuild_manifest else _manifest(store, done)
    _check_shards(store, entries, state)
    for h in state["history"]:
        try:
            checkpoint.verify(checkpoint_path(out, h["round"]), h["checkpoint_sha256"])
        except checkpoint.CorruptCheckpointError as exc:
            raise DamagedRunError(
                f"{exc}; round {h['round']}'s weights are lost (the final policy is chosen among every "
                f"round's): restore the file, or {FRESH}"
            ) from None
    return state


def _run_files(out: Path, store: ShardStore) -> list[str]:
    found = [p.name for p in sorted(store.root.glob("round_*.npz"))]
    if store.manifest_path.exists():
        found.append("shards/manifest.json")
    found += [f"checkpoints/{p.name}" for p in sorted((out / "checkpoints").glob("*.pt"))]
    found += [name for name in ("policy.pt", "refit.pt") if (out / name).exists()]
    return found


def _read_state(path: Path) -> dict:
    try:
        state = read_sealed_json(path)
        done = state["completed_rounds"]
        history = state["history"]
        int(state["step"])
        ok = isinstance(done, int) and done >= 0 and isinstance(history, list)
        ok = ok and [h["round"] for h in history] == list(range(done))
        ok = ok and all(isinstance(h["checkpoint_sha256"], str) for h in history)
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise DamagedRunError(
            f"{path} is unreadable ({type(exc).__name__}: {str(exc)[:80]}): the run's progress is lost; "
            f"restore it, or {FRESH}"
        ) from None
    if not ok:
        raise DamagedRunError(
            f"{path} is not a whole run record (rounds 0..completed_rounds-1, each with its checkpoint's "
            f"checksum): restore it, or {FRESH}"
        )
    return state


def _check_config(path: Path, state: dict, config: dict) -> None:
    recorded = state.get("config")
    if recorded is None:
        return  # recorded by runs since the check exists; an older run is resumed as before
    recorded, config = _flat(recorded), _flat(config)
    keys = sorted(set(recorded) | set(config))
    differ = [k for k in keys if k not in MAY_CHANGE and recorded.get(k) != config.get(k)]
    if differ:
        shown = ", ".join(f"{k} {recorded.get(k)!r} -> {config.get(k)!r}" for k in differ[:4])
        more = f" and {len(differ) - 4} more" if len(differ) > 4 else ""
        raise DamagedRunError(
            f"{path.parent} holds a run started with other settings ({shown}{more}): continue it with "
            f"resume={path.parent}, or {FRESH}"
        )


def _flat(tree: dict, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            out.update(_flat(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def _manifest(store: ShardStore, done: int) -> list[dict]:
    rebuild = (
        "rebuild it from the shards on disk with: "
        f"python -m primer_il.train resume={store.root.parent} rebuild_manifest=true"
    )
    if not store.manifest_path.exists():
        if done:  # before the first round completes, a shard on disk is the unlisted one in progress
            raise DamagedRunError(f"{store.manifest_path} is missing; {rebuild}")
        return []
    try:
        return store.entries()
    except CorruptShardError as exc:
        raise DamagedRunError(f"{exc}; {rebuild}") from None


def _rebuild(store: ShardStore) -> list[dict]:
    entries, skipped = store.rebuild()
    for name, why in skipped:
        print(f"rebuild_manifest: {name} left out ({why})")
    print(f"rebuild_manifest: {store.manifest_path} lists rounds {[e['round'] for e in entries]}")
    return entries


def _check_shards(store: ShardStore, entries: list[dict], state: dict) -> None:
    done = state["completed_rounds"]
    rounds = [e["round"] for e in entries]
    missing = [r for r in range(done) if r not in rounds]
    if missing:
        raise DamagedRunError(
            f"{store.manifest_path} lacks rounds {missing} of the {done} complete ones: their data are lost "
            f"(training on the rest would be training on a subset); restore the shards, or {FRESH}"
        )
    extra = [r for r in rounds if r > done]
    if extra:
        raise DamagedRunError(
            f"{store.manifest_path} lists rounds {extra} beyond the next round {done}: "
            f"not this run's data; {FRESH}"
        )
    for entry in entries:
        try:
            store.read(entry)
        except CorruptShardError as exc:
            if entry["round"] < done:
                raise DamagedRunError(
                    f"{exc}: round {entry['round']}'s data are lost; restore it, or {FRESH}"
                ) from None
            raise DamagedRunError(
                f"{exc}: it holds the round in progress, which can be collected again: python -m "
                f"primer_il.train resume={store.root.parent} rebuild_manifest=true leaves it out"
            ) from None
    total = 0
    for h in state["history"]:
        total += next(e["samples"] for e in entries if e["round"] == h["round"])
        if h.get("shard_samples", total) != total:  # recorded by runs since the check exists
            raise DamagedRunError(
                f"{store.manifest_path}: rounds 0..{h['round']} hold {total} samples, but round {h['round']} "
                f"trained on {h['shard_samples']}: the shards are not this run's; {FRESH}"
            )
