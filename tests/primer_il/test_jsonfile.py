"""Result files are strict JSON (primer_il.jsonfile)."""

import json

import numpy as np

from primer_il import jsonfile


def test_non_finite_numbers_are_written_as_null_at_any_depth():
    value = {"a": float("nan"), "b": [1.0, np.float64("inf"), (np.float32(2.5), -np.inf)], "c": np.int64(3)}
    text = jsonfile.dumps(value)
    strict = json.loads(text, parse_constant=lambda name: 1 / 0)  # NaN or Infinity would raise
    assert strict == {"a": None, "b": [1.0, None, [2.5, None]], "c": 3}


def test_finite_values_and_other_types_pass_unchanged():
    value = {"x": 1.5, "s": "nan", "n": None, "t": True}
    assert jsonfile.finite_or_none(value) == value
