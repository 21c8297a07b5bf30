import json

import pytest

from primer_il.benchmark.episodes import EpisodeLog, check_flown_with


def test_episodes_survive_reopening(tmp_path):
    log = EpisodeLog(tmp_path / "e.jsonl")
    log.add("a", 1, {"x": 1.0})
    log.add("a", 2, {"x": 2.0})
    again = EpisodeLog(tmp_path / "e.jsonl")
    assert len(again) == 2 and again.get("a", 2) == {"x": 2.0} and again.get("b", 1) is None


def test_a_line_cut_by_a_kill_is_dropped_and_flown_again(tmp_path):
    path = tmp_path / "e.jsonl"
    log = EpisodeLog(path)
    log.add("a", 1, {"x": 1.0})
    with open(path, "a") as fh:
        fh.write(json.dumps({"cell": "a", "seed": 2, "result": {"x": 2.0}})[:20])  # no newline
    again = EpisodeLog(path)
    assert len(again) == 1 and again.get("a", 2) is None
    assert [n for n, _ in again.skipped] == [2]
    again.add("a", 2, {"x": 2.0})
    # The torn line stays a line of its own; the new record follows it whole.
    third = EpisodeLog(path)
    assert len(third) == 2 and third.get("a", 2) == {"x": 2.0} and [n for n, _ in third.skipped] == [2]


def test_an_episode_is_never_recorded_twice(tmp_path):
    log = EpisodeLog(tmp_path / "e.jsonl")
    log.add("a", 1, {"x": 1.0})
    with pytest.raises(ValueError, match="already recorded"):
        log.add("a", 1, {"x": 1.0})


def test_a_run_dir_is_resumed_only_with_the_settings_it_was_flown_with(tmp_path):
    path = tmp_path / "flown_with.json"
    first = {"suite": "paper_single", "env": {"max_time": 30.0}, "checkpoint": "shipped", "precision": "int8"}
    check_flown_with(path, first)
    check_flown_with(path, dict(first))  # the same settings: resumes
    with pytest.raises(ValueError, match=r"\(checkpoint, precision differ"):
        check_flown_with(path, {**first, "checkpoint": "other.pt", "precision": "fp32"})


@pytest.mark.parametrize(
    "override", ["suite.radius_per_drone=0.5", "+suite.env.share_period=0.1", "suite.drones=[1,2]"]
)
def test_what_a_run_was_flown_with_covers_every_setting_that_changes_an_episode(tmp_path, override):
    from primer_il.benchmark.__main__ import compose_config
    from primer_il.benchmark.config import settings
    from primer_il.benchmark.episodes import flown_with

    path = tmp_path / "flown_with.json"
    check_flown_with(path, flown_with(settings(compose_config(["suite=scale"]))))
    check_flown_with(path, flown_with(settings(compose_config(["suite=scale", "seeds=30"]))))  # more seeds
    with pytest.raises(ValueError, match="differ"):
        check_flown_with(path, flown_with(settings(compose_config(["suite=scale", override]))))


def test_the_env_config_and_the_experts_are_recorded_in_full():
    from primer_il.benchmark.__main__ import compose_config
    from primer_il.benchmark.config import settings
    from primer_il.benchmark.episodes import flown_with

    recorded = flown_with(settings(compose_config(["suite=paper_single"])))
    assert recorded["env_config"]["fov_y_deg"] == 47.0  # a default the suite does not set
    assert recorded["experts"]["parm_star"]["variant"] == "parm_star"
    assert "fov_samples" in recorded["experts"]["parm"]


def test_a_corrupt_line_is_skipped_and_reported_and_every_valid_line_after_it_is_kept(tmp_path):
    path = tmp_path / "e.jsonl"
    log = EpisodeLog(path)
    for seed in range(50):
        log.add("a", seed, {"x": float(seed)})
    lines = path.read_text().splitlines(keepends=True)
    lines[3] = lines[3][:15] + "\n"  # torn in the middle of the file
    lines[7] = '{"cell": "a", "result": {}}\n'  # whole JSON, not a record
    path.write_text("".join(lines))
    before = path.read_bytes()
    again = EpisodeLog(path)
    assert len(again) == 48 and again.get("a", 3) is None and again.get("a", 49) == {"x": 49.0}
    assert [n for n, _ in again.skipped] == [4, 8]
    assert "skipped 2 unreadable line(s)" in again.report() and "48 episodes kept" in again.report()
    assert path.read_bytes() == before  # nothing rewritten
    again.add("a", 3, {"x": 3.0})
    assert EpisodeLog(path).get("a", 3) == {"x": 3.0}


def test_an_episode_recorded_twice_on_disk_is_refused(tmp_path):
    path = tmp_path / "e.jsonl"
    line = json.dumps({"cell": "a", "seed": 1, "result": {"x": 1.0}}) + "\n"
    path.write_text(line + line)
    with pytest.raises(ValueError, match="recorded twice"):
        EpisodeLog(path)


def test_an_unreadable_settings_record_is_named(tmp_path):
    path = tmp_path / "flown_with.json"
    path.write_text('{"suite": "paper_si')
    with pytest.raises(ValueError, match=r"flown_with\.json is unreadable"):
        check_flown_with(path, {"suite": "paper_single"})


def test_a_changed_digit_that_still_parses_is_caught_by_the_line_checksum(tmp_path):
    path = tmp_path / "e.jsonl"
    EpisodeLog(path).add("a", 1, {"x": 1.25})
    path.write_text(path.read_text().replace("1.25", "1.75"))
    again = EpisodeLog(path)
    assert len(again) == 0 and "CRC-32" in again.skipped[0][1]
