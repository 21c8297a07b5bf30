"""JSON that any parser reads: a value that is not a finite number is written as ``null``.

Python's ``json`` writes ``NaN`` and ``Infinity`` by default, which are not JSON: JavaScript's
``JSON.parse``, ``jq`` and strict parsers reject the whole file. Result files use NaN for "does
not apply" (a travel time where no drone arrived), so they are written through :func:`dumps`.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np


def finite_or_none(value: Any) -> Any:
    """``value`` with every non-finite float (NumPy's included) replaced by ``None``, recursively
    through dicts, lists and tuples; NumPy scalars become Python numbers."""
    if isinstance(value, dict):
        return {k: finite_or_none(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_or_none(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def dumps(value: Any, indent: int | None = 1) -> str:
    """Strict JSON text of ``value`` (non-finite numbers as ``null``)."""
    return json.dumps(finite_or_none(value), indent=indent, allow_nan=False)
