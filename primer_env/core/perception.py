"""Per-drone obstacle tracks from noisy detections, prediction, and sharing between drones.

Each drone detects an obstacle when the obstacle's centre is inside its camera frustum; a detection
is the true centre, expressed in the drone's *estimated* world frame (so it carries the drone's
localization error), plus Gaussian noise. Data association is assumed perfect (detections carry the
obstacle's identity).

A track predicts by a least-squares polynomial fit (degree ``poly_degree``) of the detections of the
last ``window`` seconds; it extrapolates at most ``extrapolate`` seconds past the last detection and
then holds that position. Drones share their tracks' fits (through the delayed message bus, by the
environment); a drone uses, per obstacle, whichever fit rests on the most recent detection, and
forgets an obstacle ``forget_after`` seconds after its last detection by anyone.

Mode ``"oracle"`` skips all of this: every obstacle is known with its exact future trajectory (in
the drone's estimated frame).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from primer_env.core.obstacles import TrefoilObstacles

FloatArray = NDArray[np.float64]
PERCEPTION_MODES = ("tracking", "oracle")


@dataclass(frozen=True)
class PerceptionConfig:
    """Perception settings.

    Args:
        mode: ``"tracking"`` (noisy FOV-limited detections) or ``"oracle"`` (perfect prediction).
        noise_sigma: standard deviation of a detection's position noise, m (>= 0).
        window: seconds of detections used by the fit (> 0).
        max_samples: detections kept per track (>= 1).
        poly_degree: degree of the fit (0, 1 or 2).
        extrapolate: seconds a fit is extrapolated past its last detection before holding (>= 0).
        forget_after: seconds after the last detection when an obstacle is dropped (> 0).
        share: whether drones share their tracks.
    """

    mode: str = "tracking"
    noise_sigma: float = 0.02
    window: float = 1.0
    max_samples: int = 20
    poly_degree: int = 2
    extrapolate: float = 1.0
    forget_after: float = 5.0
    share: bool = True

    def __post_init__(self) -> None:
        if self.mode not in PERCEPTION_MODES:
            raise ValueError(f"perception mode must be one of {PERCEPTION_MODES}, got {self.mode!r}")
        checks = {
            "noise_sigma": self.noise_sigma >= 0,
            "window": self.window > 0,
            "max_samples": self.max_samples >= 1,
            "poly_degree": self.poly_degree in (0, 1, 2),
            "extrapolate": self.extrapolate >= 0,
            "forget_after": self.forget_after > 0,
        }
        accepted = {
            "noise_sigma": ">= 0",
            "window": "> 0",
            "max_samples": ">= 1",
            "poly_degree": "0, 1 or 2",
            "extrapolate": ">= 0",
            "forget_after": "> 0",
        }
        for name, ok in checks.items():
            if not ok:
                raise ValueError(f"perception {name} must be {accepted[name]}, got {getattr(self, name)}")


@dataclass(frozen=True)
class TrackFit:
    """A track's prediction: ``p(t) = sum_k coeffs[k] (s - t_last)**k``.

    with ``s = min(t, t_last + extrapolate)`` (the prediction holds after the extrapolation).
    """

    coeffs: FloatArray  # (degree + 1, 3)
    t_last: float
    extrapolate: float

    def position(self, t: ArrayLike) -> FloatArray:
        s = np.minimum(np.atleast_1d(np.asarray(t, float)), self.t_last + self.extrapolate)
        dt = s - self.t_last
        return (dt[:, None] ** np.arange(len(self.coeffs))) @ self.coeffs


class Perception:
    """Tracks of every obstacle, for every drone.

    Args:
        num_drones: number of drones.
        obstacles: the true obstacles (used for oracle predictions only).
        config: the settings.
    """

    def __init__(self, num_drones: int, obstacles: TrefoilObstacles, config: PerceptionConfig) -> None:
        self.cfg = config
        self.obstacles = obstacles
        nd, no, w = num_drones, obstacles.num, config.max_samples
        self.hist_t = np.full((nd, no, w), -np.inf)
        self.hist_p = np.zeros((nd, no, w, 3))
        self.head = np.zeros((nd, no), dtype=np.int64)
        self.t_last = np.full((nd, no), -np.inf)
        self._fits: dict[tuple[int, int], TrackFit] = {}
        self.shared: list[dict[int, TrackFit]] = [{} for _ in range(nd)]

    @property
    def oracle(self) -> bool:
        return self.cfg.mode == "oracle"

    def detect(self, t: ArrayLike, seen: ArrayLike, measured: ArrayLike) -> None:
        """Record detections: ``seen`` ``(k, nd, no)`` bool, ``measured`` ``(k, nd, no, 3)``."""
        if self.oracle:
            return
        seen = np.asarray(seen, bool)
        w = self.cfg.max_samples
        for k, tk in enumerate(np.atleast_1d(t)):
            d, o = np.nonzero(seen[k])
            if len(d) == 0:
                continue
            h = self.head[d, o]
            self.hist_t[d, o, h] = tk
            self.hist_p[d, o, h] = measured[k, d, o]
            self.head[d, o] = (h + 1) % w
            self.t_last[d, o] = tk
            for key in zip(d.tolist(), o.tolist(), strict=True):
                self._fits.pop(key, None)

    def own_fit(self, drone: int, obstacle: int) -> TrackFit | None:
        """The drone's own fit of an obstacle, or ``None`` if it never detected it."""
        if not np.isfinite(self.t_last[drone, obstacle]):
            return None
        key = (drone, obstacle)
        fit = self._fits.get(key)
        if fit is None:
            t_last = self.t_last[drone, obstacle]
            ts = self.hist_t[drone, obstacle]
            use = ts >= t_last - self.cfg.window
            dt = ts[use] - t_last
            deg = min(self.cfg.poly_degree, int(use.sum()) - 1)
            vander = dt[:, None] ** np.arange(deg + 1)
            coeffs = np.linalg.lstsq(vander, self.hist_p[drone, obstacle][use], rcond=None)[0]
            fit = TrackFit(coeffs, float(t_last), self.cfg.extrapolate)
            self._fits[key] = fit
        return fit

    def share_payload(self, drone: int) -> dict[int, TrackFit]:
        """The drone's own fits, to broadcast to its teammates."""
        out = {}
        for o in np.nonzero(np.isfinite(self.t_last[drone]))[0]:
            out[int(o)] = self.own_fit(drone, int(o))
        return out

    def receive_share(self, drone: int, payload: dict[int, TrackFit]) -> None:
        store = self.shared[drone]
        for o, fit in payload.items():
            if o not in store or fit.t_last > store[o].t_last:
                store[o] = fit

    def predict(
        self, drone: int, t_now: float, times: ArrayLike, frame_offset: ArrayLike
    ) -> tuple[NDArray[np.int64], FloatArray]:
        """Obstacles the drone knows at ``t_now`` and their predicted centres at ``times``.

        ``frame_offset`` is the drone's localization error (estimate minus truth), used to express
        oracle predictions in its estimated frame. Returns ``(ids (k,), positions (k, m, 3))``.
        """
        times = np.atleast_1d(np.asarray(times, float))
        if self.oracle:
            ids = np.arange(self.obstacles.num)
            pos = self.obstacles.position(times).transpose(1, 0, 2) + np.asarray(frame_offset)
            return ids, pos
        ids, pos = [], []
        for o in range(self.obstacles.num):
            fit = self.own_fit(drone, o)
            other = self.shared[drone].get(o)
            if other is not None and (fit is None or other.t_last > fit.t_last):
                fit = other
            if fit is None or t_now - fit.t_last > self.cfg.forget_after:
                continue
            ids.append(o)
            pos.append(fit.position(times))
        if not ids:
            return np.zeros(0, dtype=np.int64), np.zeros((0, len(times), 3))
        return np.asarray(ids, dtype=np.int64), np.stack(pos)
