"""The fault-injection campaign in small (tests/primer_il/fault_campaign.py; its long form is
``python tests/primer_il/fault_campaign.py --trials 200``): random kills and damages, and not one
silent loss."""

import random

import pytest
from fault_campaign import bench_kill, bench_reference, log_damage, make_half, train_damage, train_kill_chain


def _no_silent(records: list[dict]) -> None:
    silent = [r for r in records if r["outcome"] == "silent"]
    assert not silent, silent


def test_damaged_episode_logs_keep_every_intact_line(tmp_path):
    rng = random.Random(0)
    records = []
    for n in range(100):
        (tmp_path / str(n)).mkdir()
        records.append(log_damage(tmp_path / str(n), rng))
    _no_silent(records)


@pytest.fixture(scope="module")
def half_run(tiny_run, tmp_path_factory):
    return make_half(tiny_run[0], tmp_path_factory.mktemp("half") / "run")


@pytest.mark.parametrize("seed", range(4))
def test_a_damaged_run_is_resumed_exactly_or_refused_by_name(tiny_run, half_run, tmp_path, seed):
    record = train_damage(tiny_run[0], half_run, tmp_path, random.Random(seed))
    _no_silent([record])
    assert record["outcome"] in ("resumed", "stopped")


def test_a_run_killed_at_random_points_ends_as_the_reference(tiny_run, tmp_path):
    records = train_kill_chain(tiny_run[0], tmp_path, random.Random(1), kills=2)
    _no_silent(records)
    assert records[-1]["outcome"] == "resumed"


def test_a_benchmark_killed_at_a_random_time_resumes_to_the_same_episodes(tmp_path):
    reference = bench_reference(tmp_path)
    (tmp_path / "trial").mkdir()
    record = bench_kill(reference, tmp_path / "trial", random.Random(2))
    _no_silent([record])
    assert record["outcome"] == "resumed"
