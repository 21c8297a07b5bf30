"""The notes that name each cell's failed episodes and what ended them, and count the experts' solves."""

import math

from primer_il.benchmark.suites import _failure_notes, _solve_notes


def _episode(seed, success, obstacle=0.0, stale=0.0, drone=0.0):
    return {"seed": float(seed), "success": float(success), "collisions_drone_obstacle": obstacle,
            "collisions_stale_track": stale, "collisions_drone_drone": drone}  # fmt: skip


def test_each_failed_episode_is_named_with_its_cause():
    cell = [_episode(1, True), _episode(2, False, obstacle=5, stale=5), _episode(3, False, obstacle=2),
            _episode(4, False, drone=1), _episode(5, False)]  # fmt: skip
    (note,) = _failure_notes({"cell": cell})
    assert note == (
        "cell: 4 of 5 failed: 2 (drone-obstacle collision, stale track), 3 (drone-obstacle collision), "
        "4 (drone-drone collision), 5 (not arrived in time)."
    )


def test_cells_without_failures_get_no_note_and_long_lists_are_cut():
    cells = {"clean": [_episode(1, True)], "bad": [_episode(s, False) for s in range(8)]}
    (note,) = _failure_notes(cells, most=3)
    assert note.startswith("bad: 8 of 8 failed: 0 (not arrived in time), 1 ")
    assert note.endswith("2 (not arrived in time) and 5 more.")


def test_episodes_flown_before_the_stale_metric_are_not_called_stale():
    old = {"seed": 7.0, "success": 0.0, "collisions_drone_obstacle": 3.0, "collisions_drone_drone": 0.0}
    (note,) = _failure_notes({"cell": [old]})
    assert "7 (drone-obstacle collision)." in note


def test_expert_cells_get_their_ipopt_runs_counted_by_status():
    eps = [{**_episode(1, True), "solve_statuses": {"optimal": 9, "timeout": 1}},
           {**_episode(2, True), "solve_statuses": {"optimal": 4, "feasible": 2}}]  # fmt: skip
    student = [_episode(1, True), _episode(2, True)]
    notes = _solve_notes({"PARM* x1": eps, "PRIMER x6": student})
    assert (
        notes[0]
        == "PARM* x1: 16 IPOPT runs (one per initial guess of each solve): 13 optimal, 2 feasible, 1 timeout."
    )
    assert len(notes) == 2 and "max_cpu_time" in notes[1]
    assert _solve_notes({"PRIMER x6": student}) == []


def test_travel_time_averages_the_arrivals_and_cost_the_successes():
    from primer_il.benchmark.suites import _cost
    from primer_il.evaluation import mean_travel_time as _travel

    crashed = {"success": 0.0, "all_arrived": 0.0, "travel_time": 1.7, "cost": 900.0}
    arrived_but_hit = {"success": 0.0, "all_arrived": 1.0, "travel_time": 6.0, "cost": 30.0}
    clean = {"success": 1.0, "all_arrived": 1.0, "travel_time": 5.0, "cost": 20.0}
    assert _travel([crashed, arrived_but_hit, clean]) == 5.5
    assert _cost([crashed, arrived_but_hit, clean]) == 20.0
    assert math.isnan(_travel([crashed])) and math.isnan(_cost([crashed, arrived_but_hit]))


def test_cost_terms_average_the_successes_and_pair_on_the_seeds_both_won():
    from primer_il.benchmark.suites import _cost_terms

    def episode(seed, success, cost, time=10.0):
        terms = {"cost_time": time, "cost_final": cost - time, "cost_fov": 0.0, "cost_yaw": 0.0}
        return {"seed": seed, "success": success, "cost": cost, "all_arrived": 1.0, **terms}

    expert = [episode(1, 1.0, 20.0), episode(2, 1.0, 30.0), episode(3, 1.0, 25.0), episode(4, 0.0, 900.0)]
    student = [episode(1, 1.0, 22.0, 12.0), episode(2, 1.0, 36.0, 12.0), episode(3, 0.0, 800.0),
               episode(4, 1.0, 40.0)]  # fmt: skip
    ref = _cost_terms(expert, expert)
    assert ref["cost_time"] == 10.0 and ref["cost_final"] == 15.0  # seeds 1-3 (4 crashed)
    assert math.isnan(ref["cost_vs_ref"]) and math.isnan(ref["paired_runs"])
    gap = _cost_terms(student, expert)
    assert gap["cost_time"] == (12 + 12 + 10) / 3
    assert gap["paired_runs"] == 2  # seeds 1 and 2: 3 and 4 have a failure
    assert gap["cost_vs_ref"] == 4.0 and gap["cost_vs_ref_se"] == 2.0  # diffs 2 and 6
    assert gap["cost_vs_ref_pct"] == 100.0 * 4.0 / 25.0
    alone = _cost_terms([episode(5, 1.0, 20.0)], expert)  # no common seed
    assert math.isnan(alone["cost_vs_ref"]) and math.isnan(alone["paired_runs"])
