"""The expert benchmark's CLI runs end to end on a tiny budget and writes its table."""

from __future__ import annotations

from experts import bench


def test_bench_cli_writes_every_row(tmp_path) -> None:
    out = tmp_path / "experts.md"
    bench.main(["--scenes", "1", "--flights", "0", "--out", str(out)])
    rows = [
        line
        for line in out.read_text().splitlines()
        if line.startswith("| 1 agent") or line.startswith("| 3 agents")
    ]
    assert len(rows) == 12  # 2 envs x (PARM, PARM*) x (1 trajectory, 6 on one core, 6 on two)
    assert all("nan" not in row for row in rows)
