"""The results table with the paper's values beside ours."""

from primer_il.benchmark.report import paper_table, side_by_side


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
