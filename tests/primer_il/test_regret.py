"""The offline regret of a student's picks against the expert's labels (primer_il.regret)."""

import numpy as np
import pytest

from primer_il.planners import build_planner
from primer_il.regret import load_states, main, regret


def test_a_selection_offered_the_label_never_picks_worse_than_it(tiny_run):
    run, _ = tiny_run
    states, labels = load_states(run, 40)
    planner = build_planner(
        "primer", smoothing=0.0, retime=False, snap_to_goal=False, companions=[], clearance=0.0
    )
    network = planner.propose
    # The label appended to the network's candidates, in the order regret() draws the states.
    offered = iter(labels)
    planner.propose = lambda obs: np.stack([np.concatenate([c, next(offered)[None]]) for c in network(obs)])
    result = regret(planner, states, labels)
    assert result.label_feasible.any(), "the tiny run's labels are all infeasible: nothing tested"
    assert np.all(result.pick_feasible[result.label_feasible])
    assert np.nanmax(result.cost) <= 1e-9  # the pick is the label or scores below it


def test_the_cli_prints_one_line_per_policy_and_pairs_them(tiny_run, capsys):
    run, _ = tiny_run
    policy = str(run / "policy.pt")
    main([str(run), "--count", "12", "--checkpoint", policy, "--checkpoint", policy])
    out = capsys.readouterr().out.strip().splitlines()
    assert out[0].endswith("labelled states") and len(out) == 3, out
    assert out[1].startswith(f"{run / 'policy.pt'}: pick infeasible in")
    # The same policy twice: every per-state difference is zero.
    assert "median +0.000, trimmed mean +0.000 +- 0.000" in out[2], out[2]


@pytest.mark.parametrize(
    ("args", "named"),
    [(["{missing}"], "is not a training run directory"), (["{run}", "--count", "0"], "count must be")],
)
def test_bad_arguments_are_named(tiny_run, tmp_path, capsys, args, named):
    run, _ = tiny_run
    argv = [a.format(missing=tmp_path / "nope", run=run) for a in args]
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("primer_il.regret: error:") and named in err[0], err
    assert not (tmp_path / "nope").exists()  # nothing was created where the run was looked for
