"""Quick runs of every suite through the real CLI, on tiny settings (the shipped policy flies)."""

import json
import math
import subprocess
import sys

import pytest

from primer_il.compare import TERMS

# Columns and their valid ranges (None: no bound on that side).
RANGES = {
    "runs": (1, None), "cost": (None, None), "compute_ms": (0, None), "success": (0, 100),
    "success_lo": (0, 100), "success_hi": (0, 100),
    "obst_failure": (0, 100), "dyn_failure": (0, 100), "travel_time": (0, None), "fov_rate": (0, 100),
    "max_cont_fov_frames": (0, None), "transl_viol": (0, 100), "yaw_viol": (0, 100),
    "collisions_dd": (0, None), "collisions_do": (0, None),
    "collisions_stale": (0, None), "median_ms": (0, None),
    "network_selection_ms": (0, None), "check_ms": (0, None), "compute_ms_per_drone": (0, None),
    "compute_mean_ms": (0, None), "compute_mean_ms_per_drone": (0, None),
    "drones": (1, None), "obstacles": (1, None), "trajs": (1, 6),
    "paired_runs": (1, None), "cost_vs_ref_se": (0, None), "cost_yaw": (0, None), "cost_time": (0, None),
    "cost_final": (0, None),
}  # fmt: skip
#: paper_single's paired columns, which do not apply to the reference (the first row).
PAIRED = ("paired_runs", "cost_vs_ref", "cost_vs_ref_se", "cost_vs_ref_pct")

TINY = {
    "paper_single": ["suite.env.max_time=4"],
    "paper_multi": ["suite.env.max_time=3", "suite.video=false"],
    "speed": ["suite.quick.observations=4", "suite.quick.batch_drones=[1,4]", "suite.quick.swarm_time=1.5"],
    "scale": ["suite.env.max_time=3", "suite.quick.drones=[1,3]", "suite.quick.obstacles=[2]"],
}


def benchmark(tmp_path, suite, *extra):
    out = tmp_path / suite
    cmd = [sys.executable, "-m", "primer_il.benchmark", f"suite={suite}", "quick=true", "publish=false",
           f"run_dir={out}", *TINY[suite], *extra]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out, proc


@pytest.mark.parametrize("suite", list(TINY))
def test_a_quick_run_writes_complete_results(tmp_path, suite):
    out, _ = benchmark(tmp_path, suite)
    for name in ("results.json", "results.csv", "results.md"):
        assert (out / name).is_file(), name
    data = json.loads((out / "results.json").read_text(), parse_constant=_not_json)  # strict JSON
    assert data["rows"], "no rows"
    for row in data["rows"]:
        assert set(data["columns"]) <= set(row), set(data["columns"]) - set(row)
        for col in data["columns"]:
            val = row[col]
            if isinstance(val, str):
                continue
            if suite == "speed" and col in ("ratio", "network_selection_ms", "check_ms") and val is None:
                continue  # a column that does not apply to that row (the table shows "-")
            if col in PAIRED and val is None and (row is data["rows"][0] or row["success"] == 0):
                continue  # the reference itself, or no seed that both flew successfully
            if col in ("travel_time", "cost", *TERMS) and val is None:
                assert row["success"] == 0, (col, row)  # averaged over arrivals / successes only
                continue
            assert math.isfinite(val), (col, val)
            lo, hi = RANGES.get(col, (None, None))
            assert lo is None or val >= lo, (col, val)
            assert hi is None or val <= hi, (col, val)
    for row in data["rows"]:
        if "success" in row:
            assert row["success_lo"] <= row["success"] <= row["success_hi"], row
        if "collisions_stale" in row:
            assert row["collisions_stale"] <= row["collisions_do"], row
    header = (out / "results.csv").read_text().splitlines()[0].split(",")
    assert header == data["columns"]
    assert list(out.glob("*.png")), "no figure"
    if suite in ("paper_single", "paper_multi"):
        assert "The paper's" in (out / "results.md").read_text()
    if suite != "speed":
        assert "Wilson score interval" in (out / "results.md").read_text()
        for row in data["rows"]:
            median, mean = (row[c] for c in data["columns"] if c.startswith("compute_"))
            assert median > 0 and mean > 0, row
    else:  # timed on states, not episodes per cell: the files say which
        assert "4 decision states of PRIMER's flights of seeds 3000000000" in (out / "results.md").read_text()
        assert "episode(s) per cell" not in (out / "results.md").read_text()
        assert data["seeds"][0] == 3_000_000_000
        for row in data["rows"][-2:]:  # each step's total includes its network and selection
            assert row["median_ms"] >= row["network_selection_ms"] > 0 and row["check_ms"] >= 0, row
    if suite == "paper_single":  # the expert's IPOPT runs are counted per episode, the student's not
        for key, eps in data["episodes"].items():
            counted = [sum(e.get("solve_statuses", {}).values()) for e in eps]
            assert all(n > 0 for n in counted) if "PARM" in key else not any(counted), (key, counted)
        assert "IPOPT runs (one per initial guess" in (out / "results.md").read_text()
        assert "## The cost, term by term, and paired against PARM*" in (out / "results.md").read_text()
        assert all(data["rows"][0][c] is None for c in PAIRED), data["rows"][0]


def _not_json(name):
    raise AssertionError(f"results.json holds {name}, which is not JSON")


def test_a_rerun_in_the_same_directory_flies_nothing_again(tmp_path):
    out, _ = benchmark(tmp_path, "paper_single")
    lines = (out / "episodes.jsonl").read_text().splitlines()
    _, proc = benchmark(tmp_path, "paper_single")
    assert f"({len(lines)} episodes already done" in proc.stdout
    assert (out / "episodes.jsonl").read_text().splitlines() == lines


@pytest.mark.parametrize(
    ("override", "named"),
    [
        ("suite=nope", "suite"),
        ("seeds=0", "seeds"),
        ("precision=fp16", "precision"),
        ("suite.env.max_time=-1", "max_time"),
        ("suite.planners=[{name: rrt, trajs: 1}]", "suite.planners"),
        ("suite.quick.drones=[0]", "suite.drones"),
        ("suite.env.no_such_field=1", "no_such_field"),  # not in the suite file, and no env field
        ("+suite.env.drone_size=10", "suite.env: drone_size must be in (0, 2] m"),
        ("+suite.env.no_such_field=1", "no_such_field"),
    ],
)
def test_bad_settings_fail_with_one_line(tmp_path, override, named):
    proc = subprocess.run(
        [sys.executable, "-m", "primer_il.benchmark", "suite=scale", "quick=true", "publish=false",
         f"run_dir={tmp_path}", override],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and named in lines[0], proc.stderr
