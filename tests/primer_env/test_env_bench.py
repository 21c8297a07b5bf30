"""The env benchmark's stage timers: every stage is found, shares add up, nothing stays wrapped."""

from primer_env import bench
from primer_env.simulation import Swarm


def test_stage_shares_cover_the_step_and_leave_the_code_as_it_was():
    before = Swarm.__dict__["_run_events"]
    shares = bench.stage_shares(3, 2, steps=30)
    assert set(shares) == {*bench.STAGES, bench.OTHER}
    assert all(0.0 <= v <= 1.0 for v in shares.values()) and abs(sum(shares.values()) - 1.0) < 1e-9
    assert shares["planning cycle"] > 0 and shares["observation"] > 0
    assert Swarm.__dict__["_run_events"] is before


def test_the_cli_prints_one_row_per_drone_count(capsys):
    bench.main(["--steps", "20", "--repeats", "1", "--drones", "1", "3"])
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| ")]
    assert [r.split("|")[1].strip() for r in rows[1:]] == ["1", "3"]
