"""Box obstacles flying trefoil knots (docs/environment.md#scenarios), with exact positions at any time.

With ``tau = t / slower``::

    x = sx / 6 * (sin(tau + o) + 2 sin(2 tau + o)) + x0
    y = sy / 5 * (cos(tau + o) - 2 cos(2 tau + o)) + y0
    z = sz / 2 * (-sin(3 tau + o)) + z0
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]
_HARMONICS = np.array([1.0, 2.0, 3.0])[:, None, None]  # multiples of tau in the knot's terms


@dataclass(frozen=True)
class TrefoilObstacles:
    """A set of ``n`` axis-aligned box obstacles, each on its own trefoil knot.

    Args:
        center: knot centres ``(x0, y0, z0)``, shape ``(n, 3)``.
        scale: knot scales ``(sx, sy, sz)``, shape ``(n, 3)``; zero gives a static obstacle.
        offset: phase offsets ``o``, shape ``(n,)``.
        slower: time dilation (> 0), shape ``(n,)``; the period is ``2 pi slower``.
        size: full box edge lengths, shape ``(n, 3)``.
    """

    center: FloatArray
    scale: FloatArray
    offset: FloatArray
    slower: FloatArray
    size: FloatArray

    def __post_init__(self) -> None:
        n = len(self.center)
        for name, shape in (
            ("center", (n, 3)),
            ("scale", (n, 3)),
            ("offset", (n,)),
            ("slower", (n,)),
            ("size", (n, 3)),
        ):
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.shape != shape:
                raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"{name} must be finite")
            object.__setattr__(self, name, arr)
        if np.any(self.slower <= 0):
            raise ValueError(f"slower must be > 0, got {self.slower.tolist()}")
        if np.any(self.size <= 0):
            raise ValueError("size must be > 0 on every axis")

    @functools.cached_property
    def gain(self) -> FloatArray:
        """The per-axis amplitudes ``(sx / 6, sy / 5, sz / 2)``, shape ``(n, 3)``."""
        return self.scale / np.array([6.0, 5.0, 2.0])

    @property
    def num(self) -> int:
        return len(self.center)

    def position(self, t: ArrayLike) -> FloatArray:
        """Box centres at times ``t``: shape ``(len(t), n, 3)``."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        tau = t[:, None] / self.slower[None, :]
        o = self.offset[None, :]
        # One sine call for the three harmonics, one cosine call for the first two.
        phase = tau * _HARMONICS + o
        sin, cos = np.sin(phase), np.cos(phase[:2])
        gain = self.gain
        out = np.empty((len(t), self.num, 3))
        out[..., 0] = gain[:, 0] * (sin[0] + 2.0 * sin[1])
        out[..., 1] = gain[:, 1] * (cos[0] - 2.0 * cos[1])
        out[..., 2] = gain[:, 2] * (-sin[2])
        out += self.center
        return out

    def velocity(self, t: ArrayLike) -> FloatArray:
        """Box-centre velocities at times ``t``: shape ``(len(t), n, 3)``."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        tau = t[:, None] / self.slower[None, :]
        o = self.offset[None, :]
        k = 1.0 / self.slower[None, :]
        x = self.scale[:, 0] / 6.0 * (np.cos(tau + o) + 4.0 * np.cos(2.0 * tau + o)) * k
        y = self.scale[:, 1] / 5.0 * (-np.sin(tau + o) + 4.0 * np.sin(2.0 * tau + o)) * k
        z = self.scale[:, 2] / 2.0 * (-3.0 * np.cos(3.0 * tau + o)) * k
        return np.stack([x, y, z], axis=-1)

    def speed_bound(self) -> FloatArray:
        """Per-axis bound on |velocity| over all time: shape ``(n, 3)`` (from the formula)."""
        gains = np.array([5.0 / 6.0, 5.0 / 5.0, 3.0 / 2.0])
        return np.abs(self.scale) * gains[None, :] / self.slower[:, None]
