import json

import numpy as np
import pytest

from primer_il.compare import load_episodes, main, paired


def _write(path, costs, successes=None, travel=None):
    successes = successes or [1.0] * len(costs)
    travel = travel or [6.0] * len(costs)
    episodes = [
        {"seed": float(seed), "cost": c, "success": s, "all_arrived": s, "travel_time": t, "cost_time": 12.0}
        for (seed, c), s, t in zip(costs.items(), successes, travel, strict=True)
    ]
    path.write_text(json.dumps({"summary": {}, "episodes": episodes}))
    return path


def test_the_paired_difference_is_per_seed_with_its_standard_error(tmp_path):
    ref = load_episodes(_write(tmp_path / "ref.json", {1: 20.0, 2: 22.0, 3: 24.0}))
    other = load_episodes(_write(tmp_path / "o.json", {2: 25.0, 3: 26.0, 4: 99.0}))  # seeds 2, 3 shared
    p = paired(ref, other)
    diffs = np.array([3.0, 2.0])
    assert p.n == 2 and p.mean == pytest.approx(2.5)
    assert p.stderr == pytest.approx(diffs.std(ddof=1) / np.sqrt(2))
    assert p.percent == pytest.approx(100 * 2.5 / 23.0)


def test_both_succeeded_leaves_out_failed_episodes(tmp_path):
    ref = load_episodes(_write(tmp_path / "ref.json", {1: 20.0, 2: 22.0}))
    other = load_episodes(_write(tmp_path / "o.json", {1: 500.0, 2: 23.0}, successes=[0.0, 1.0]))
    assert paired(ref, other).mean == pytest.approx(240.5)
    p = paired(ref, other, both_succeeded=True)
    assert p.n == 1 and p.mean == pytest.approx(1.0) and p.stderr == 0.0


def test_no_common_seed_is_an_error(tmp_path):
    ref = load_episodes(_write(tmp_path / "ref.json", {1: 20.0}))
    other = load_episodes(_write(tmp_path / "o.json", {2: 20.0}))
    with pytest.raises(ValueError, match="no seed in common"):
        paired(ref, other)


def test_the_cli_prints_summaries_and_names_a_bad_file(tmp_path, capsys):
    ref = _write(tmp_path / "ref.json", {1: 20.0, 2: 22.0})
    other = _write(tmp_path / "o.json", {1: 21.0, 2: 24.0})
    main([str(ref), str(other)])
    out = capsys.readouterr().out
    assert "2 episodes, success 100.0%" in out and "all common seeds (2 seeds): +1.50 +- 0.50" in out
    (tmp_path / "bad.json").write_text("{}")
    for bad in ("missing.json", "bad.json"):
        with pytest.raises(SystemExit) as exc:
            main([str(ref), str(tmp_path / bad)])
        assert exc.value.code == 2
        assert bad in capsys.readouterr().err


def test_the_summary_averages_travel_over_the_arrivals(tmp_path, capsys):
    ref = _write(tmp_path / "ref.json", {1: 20.0, 2: 22.0, 3: 900.0}, [1.0, 1.0, 0.0], [6.0, 7.0, 1.5])
    main([str(ref), str(ref)])
    assert "travel 6.50 s (the 2 arrived)" in capsys.readouterr().out  # the crash at 1.5 s left out


def test_the_percentage_is_of_the_reference_magnitude(tmp_path):
    ref = load_episodes(_write(tmp_path / "ref.json", {1: -10.0, 2: -12.0}))
    other = load_episodes(_write(tmp_path / "o.json", {1: -9.0, 2: -11.0}))
    assert paired(ref, other).percent == pytest.approx(100 * 1.0 / 11.0)  # worse by 1: positive


def test_a_file_without_the_compared_fields_is_named(tmp_path):
    path = tmp_path / "old.json"
    path.write_text(json.dumps({"episodes": [{"seed": 1.0, "cost": 20.0, "success": 1.0}]}))
    with pytest.raises(ValueError, match=r"old\.json.*lacks travel_time, all_arrived"):
        load_episodes(path)
