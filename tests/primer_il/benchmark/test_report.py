"""The results table with the paper's values beside ours."""

import os

from primer_il.benchmark.report import machine, paper_table, side_by_side


def test_each_of_our_cells_gets_the_papers_value_of_the_same_planner_beside_it():
    rows = [
        {"planner": "PRIMER", "trajs": 6, "runs": 20, "cost": 28.5, "compute_ms": 0.5, "success": 95.0,
         "success_lo": 76.4, "obst_failure": 5.0, "dyn_failure": 0.0},
    ]  # fmt: skip
    columns = list(rows[0])
    table = side_by_side(columns, rows, paper_table("paper_single")).splitlines()
    # The interval has no counterpart in the paper's table: left out.
    assert table[0].split(" | ")[3:] == ["avg cost", "compute [ms]", "success [%]", "obst. failure [%]",
                                         "dyn. failure [%] |"]  # fmt: skip
    assert table[2] == "| PRIMER | 6 | 20 | 28.5 / 431 | 0.5 / 0.8008 | 95 / 100 | 5 / 0 | 0 / 0 |"


def test_the_exchange_rows_are_matched_on_environment_planner_and_trajectories():
    row = {"env": "3 agents + 2 obst", "planner": "PARM*", "trajs": 6, "runs": 20, "travel_time": 10.2}
    table = side_by_side(list(row), [row], paper_table("paper_multi")).splitlines()
    assert table[2] == "| 3 agents + 2 obst | PARM* | 6 | 20 | 10.2 / 14.1 |"


CPUINFO = """processor\t: 0
vendor_id\t: AuthenticAMD
cpu family\t: 23
model\t\t: 1
model name\t: AMD EPYC
cpu MHz\t\t: 1996.250

processor\t: 1
cpu family\t: 25
model name\t: another CPU
"""


def test_machine_names_the_family_model_and_clock_of_the_first_processor():
    assert machine(CPUINFO) == f"AMD EPYC (family 23, model 1, 1996 MHz), {os.cpu_count()} cores"


def test_machine_leaves_out_what_cpuinfo_does_not_give():
    text = CPUINFO.replace("cpu MHz\t\t: 1996.250\n", "cpu MHz\t\t: unknown\n").replace("model\t\t: 1\n", "")
    assert machine(text) == f"AMD EPYC (family 23), {os.cpu_count()} cores"
    assert machine("").endswith(f", {os.cpu_count()} cores")
