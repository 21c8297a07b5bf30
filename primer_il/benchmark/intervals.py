"""Confidence intervals for the success rates of the benchmark's cells.

A cell of 20 episodes that succeeds 19 times reports 95 %; the interval says what that run can
and cannot tell apart (19 / 20 is consistent with a true rate anywhere from about 76 to 99 %, so
with the paper's 100 % too). The Wilson score interval is used because it stays inside [0, 1]
and, unlike the normal approximation, does not collapse to a point at 0 or n successes.
"""

from __future__ import annotations

import math

#: Two-sided 95 % normal quantile.
Z_95 = 1.959963984540054


def wilson_interval(successes: int, runs: int, z: float = Z_95) -> tuple[float, float]:
    """The Wilson score interval ``(low, high)``, as fractions, of ``successes`` in ``runs``.

    Raises ``ValueError`` unless ``0 <= successes <= runs``, ``runs >= 1`` and ``z > 0``.
    """
    if runs < 1:
        raise ValueError(f"runs must be >= 1, got {runs}")
    if not 0 <= successes <= runs:
        raise ValueError(f"successes must be within [0, runs={runs}], got {successes}")
    if not z > 0:
        raise ValueError(f"z must be > 0, got {z}")
    p = successes / runs
    z2 = z * z
    denom = 1.0 + z2 / runs
    centre = (p + z2 / (2 * runs)) / denom
    half = z * math.sqrt(p * (1.0 - p) / runs + z2 / (4 * runs * runs)) / denom
    # At 0 or n successes the bound is exactly 0 or 1; rounding must not put it a hair inside.
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == runs else min(1.0, centre + half)
    return low, high
