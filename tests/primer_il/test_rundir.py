"""A damaged run directory is refused up front with a named file, or resumed exactly; never a subset."""

import json
import shutil
from pathlib import Path

import pytest
from fault_campaign import digests, make_half
from training_runs import TINY, assert_same_run, manifest, train_cli

from primer_il.dataset import ShardStore, write_sealed_json


def _refused(run: Path, *named: str, extra: tuple[str, ...] = ()) -> str:
    before = digests(run)
    proc = train_cli(f"resume={run}", *extra, timeout=300)
    line = proc.stderr.strip().splitlines()[-1]
    assert proc.returncode == 1, proc.stderr[-2000:]
    assert line.startswith("primer_il.train: error:") and all(n in line for n in named), line
    assert digests(run) == before, "a refused resume changed the run's files"
    return line


def test_a_deleted_manifest_is_refused_and_rebuilt_on_request_to_the_same_run(tiny_run, tmp_path):
    run = make_half(tiny_run[0], tmp_path / "run")
    (run / "shards" / "manifest.json").unlink()
    _refused(run, "manifest.json is missing", "rebuild_manifest=true")
    proc = train_cli(f"resume={run}", "rebuild_manifest=true", timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "rebuild_manifest:" in proc.stdout + proc.stderr
    assert_same_run(run, tiny_run[0])  # round 1 trained on rounds 0 and 1, not on its own shard


def test_a_deleted_state_is_refused_and_the_checkpoints_are_left_alone(tiny_run, tmp_path):
    run = shutil.copytree(tiny_run[0], tmp_path / "run")
    (run / "state.json").unlink()
    _refused(run, "state.json is missing", "round_000.pt", "hydra.run.dir=NEW_DIR")


@pytest.mark.parametrize("cut", [0, 10, 200, "digit"])
def test_a_truncated_or_changed_state_is_named(tiny_run, tmp_path, cut):
    run = shutil.copytree(tiny_run[0], tmp_path / "run")
    path = run / "state.json"
    text = path.read_text()
    if cut == "digit":  # still valid JSON: a changed validation figure would pick another round
        at = text.index('"eval_cost": ') + len('"eval_cost": ')
        path.write_text(text[:at] + str((int(text[at]) + 1) % 10) + text[at + 1 :])
    else:
        path.write_text(text[:cut])
    _refused(run, "state.json is unreadable")


def test_a_truncated_shard_is_found_before_any_labeling(tiny_run, tmp_path):
    run = make_half(tiny_run[0], tmp_path / "run")
    shard = run / "shards" / "round_000.npz"
    shard.write_bytes(shard.read_bytes()[:-50])
    line = _refused(run, "round_000.npz", "truncated")
    assert "round 0's data are lost" in line
    assert [e["round"] for e in manifest(run)] == [0]  # nothing added


def test_an_older_damaged_checkpoint_is_found(tiny_run, tmp_path):
    from primer_il.rundir import DamagedRunError, open_run

    run = shutil.copytree(tiny_run[0], tmp_path / "run")
    path = run / "checkpoints" / "round_000.pt"  # not the one a resume loads
    data = bytearray(path.read_bytes())
    data[1000] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(DamagedRunError, match=r"round_000\.pt.*checksum"):
        open_run(run, ShardStore(run / "shards"), json.loads((run / "state.json").read_text())["config"])


def test_a_run_directory_given_other_settings_is_refused(tiny_run, tmp_path):
    run = shutil.copytree(tiny_run[0], tmp_path / "run")
    proc = train_cli(*TINY, "seed=1", f"hydra.run.dir={run}", timeout=300)
    assert proc.returncode == 1 and "seed 0 -> 1" in proc.stderr.strip().splitlines()[-1], proc.stderr[-2000:]


def test_shards_that_do_not_add_up_to_what_the_rounds_trained_on_are_refused(tiny_run, tmp_path):
    from primer_il.rundir import DamagedRunError, open_run

    run = shutil.copytree(tiny_run[0], tmp_path / "run")
    entries = manifest(run)
    entries[1]["samples"] += 1  # a manifest of other data with matching files would read like this
    write_sealed_json(run / "shards" / "manifest.json", {"shards": entries})
    config = json.loads((run / "state.json").read_text())["config"]
    with pytest.raises(DamagedRunError, match="not this run's"):
        open_run(run, ShardStore(run / "shards"), config)


def test_a_rebuild_that_lacks_a_complete_round_is_refused(tiny_run, tmp_path):
    from primer_il.rundir import DamagedRunError, open_run

    run = shutil.copytree(tiny_run[0], tmp_path / "run")
    (run / "shards" / "manifest.json").unlink()
    shard = run / "shards" / "round_001.npz"
    shard.write_bytes(shard.read_bytes()[: len(shard.read_bytes()) // 2])
    config = json.loads((run / "state.json").read_text())["config"]
    with pytest.raises(DamagedRunError, match=r"lacks rounds \[1\]"):
        open_run(run, ShardStore(run / "shards"), config, rebuild_manifest=True)


def test_a_new_run_records_its_settings_before_anything_else(tmp_path):
    from primer_il.rundir import DamagedRunError, open_run

    config = {"seed": 0, "dagger": {"rounds": 2}}
    state = open_run(tmp_path, ShardStore(tmp_path / "shards"), config)
    assert (
        state["completed_rounds"] == 0
        and json.loads((tmp_path / "state.json").read_text())["config"] == config
    )
    with pytest.raises(DamagedRunError, match="rebuild_manifest=true needs a run"):
        open_run(tmp_path / "other", ShardStore(tmp_path / "other" / "shards"), config, rebuild_manifest=True)


@pytest.mark.parametrize("damage", ["truncate", "garbage"])
def test_a_damaged_overrides_file_is_named_in_one_line(tiny_run, tmp_path, damage):
    run = shutil.copytree(tiny_run[0], tmp_path / "run")
    path = run / ".hydra" / "overrides.yaml"
    text = path.read_text()
    path.write_text(text[: text.index("dagger=tiny") + 8] if damage == "truncate" else "{[:\n")
    proc = train_cli(f"resume={run}", timeout=300)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1 and "overrides.yaml" in lines[0], proc.stderr[-2000:]
