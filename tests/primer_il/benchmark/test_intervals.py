"""The success rates' Wilson interval, against values worked out by hand from its formula."""

import pytest

from primer_il.benchmark.intervals import wilson_interval


@pytest.mark.parametrize(
    ("successes", "runs", "low", "high"),
    [
        (19, 20, 0.76387, 0.99112),  # the exchanges' 95 %
        (20, 20, 0.83887, 1.0),
        (0, 20, 0.0, 0.16113),
        (10, 20, 0.29929, 0.70071),
        (1, 1, 0.20654, 1.0),
    ],
)
def test_the_interval_matches_the_formula(successes, runs, low, high):
    lo, hi = wilson_interval(successes, runs)
    assert lo == pytest.approx(low, abs=1e-5)
    assert hi == pytest.approx(high, abs=1e-5)


def test_the_interval_narrows_with_more_runs_and_holds_the_rate():
    widths = []
    for runs in (10, 100, 1000):
        lo, hi = wilson_interval(runs * 9 // 10, runs)
        assert lo < 0.9 < hi
        widths.append(hi - lo)
    assert widths[0] > widths[1] > widths[2]


@pytest.mark.parametrize(
    ("args", "named"),
    [((1, 0), "runs"), ((-1, 5), "successes"), ((6, 5), "successes"), ((1, 5, 0.0), "z")],
)
def test_bad_counts_are_refused_by_name(args, named):
    with pytest.raises(ValueError, match=named):
        wilson_interval(*args)
