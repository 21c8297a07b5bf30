import json

import numpy as np
import pytest

from primer_il.dataset import FIELDS, CorruptShardError, ShardStore


def _arrays(n, slots=4, seed=0):
    rng = np.random.default_rng(seed)
    shapes = {
        "own": (11,), "obstacles": (slots, 33), "obstacles_mask": (slots,), "agents": (2, 33),
        "agents_mask": (2,), "expert_actions": (1, 22), "expert_mask": (1,), "expert_costs": (1,),
        "status": (), "solve_time": (),
    }  # fmt: skip
    return {k: rng.uniform(-1, 1, (n, *shapes[k])).astype(np.float32) for k in FIELDS}


def test_round_trip_and_manifest(tmp_path):
    store = ShardStore(tmp_path)
    a, b = _arrays(5, seed=0), _arrays(3, seed=1)
    store.write(0, a)
    store.write(1, b)
    assert store.rounds() == [0, 1]
    manifest = json.loads((tmp_path / "manifest.json").read_text())
    assert [e["samples"] for e in manifest["shards"]] == [5, 3]
    data = ShardStore(tmp_path).load()
    for key in FIELDS:
        np.testing.assert_array_equal(data[key], np.concatenate([a[key], b[key]]))
    assert not list(tmp_path.glob(".*.tmp"))  # no temporary file left behind


def test_a_round_is_written_once(tmp_path):
    store = ShardStore(tmp_path)
    store.write(0, _arrays(2))
    with pytest.raises(ValueError, match="already has a shard"):
        store.write(0, _arrays(2))


def test_slot_sets_are_padded_to_the_widest(tmp_path):
    store = ShardStore(tmp_path)
    store.write(0, _arrays(2, slots=2))
    store.write(1, _arrays(3, slots=5))
    data = store.load()
    assert data["obstacles"].shape == (5, 5, 33)
    assert np.all(data["obstacles_mask"][:2, 2:] == 0)


def test_a_corrupted_shard_is_reported(tmp_path):
    store = ShardStore(tmp_path)
    store.write(0, _arrays(4))
    path = tmp_path / "round_000.npz"
    raw = bytearray(path.read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    path.write_bytes(bytes(raw))
    with pytest.raises(CorruptShardError, match=r"round_000\.npz"):
        store.load()


def test_a_missing_shard_is_reported(tmp_path):
    store = ShardStore(tmp_path)
    store.write(0, _arrays(4))
    (tmp_path / "round_000.npz").unlink()
    with pytest.raises(CorruptShardError, match="cannot be read"):
        store.load()


def test_an_orphan_file_is_not_data(tmp_path):
    """A shard file renamed into place but not yet in the manifest (killed in between) is ignored
    and replaced when its round is redone."""
    store = ShardStore(tmp_path)
    store.write(0, _arrays(2))
    (tmp_path / "round_001.npz").write_bytes(b"partial")
    assert store.rounds() == [0]
    assert len(store.load()["own"]) == 2
    store.write(1, _arrays(3))
    assert len(store.load()["own"]) == 5


def test_bad_arrays(tmp_path):
    store = ShardStore(tmp_path)
    arrays = _arrays(2)
    del arrays["status"]
    with pytest.raises(ValueError, match="lack"):
        store.write(0, arrays)
    arrays = _arrays(2)
    arrays["own"] = arrays["own"][:1]
    with pytest.raises(ValueError, match="sample count"):
        store.write(0, arrays)
