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
from numba import njit
from numpy.typing import ArrayLike, NDArray

from primer_env.core.obstacles import TrefoilObstacles

_EYE3 = np.eye(3)

#: The message-bus kind of a track share (column ``a``: its :meth:`Perception.share` row).
KIND_SHARE = 2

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

    Whether and how often tracks are shared is the environment's business (it carries them over
    its delayed message bus): see ``EnvConfig.share_obstacles`` and ``share_period``.
    """

    mode: str = "tracking"
    noise_sigma: float = 0.02
    window: float = 1.0
    max_samples: int = 20
    poly_degree: int = 2
    extrapolate: float = 1.0
    forget_after: float = 5.0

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
    """Tracks of every obstacle, for every drone (all fits computed in one batch).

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
        self.hist_new = np.zeros((nd, no, w), dtype=bool)
        self.head = np.zeros((nd, no), dtype=np.int64)
        self.t_last = np.full((nd, no), -np.inf)
        self.coeffs = np.zeros((nd, no, 3, 3))  # own fits, ascending powers (unused rows zero)
        self._dirty = np.zeros((nd, no), dtype=bool)
        self.shared_coeffs = np.zeros((nd, no, 3, 3))
        self.shared_t_last = np.full((nd, no), -np.inf)
        self.share_coeffs = np.zeros((max(8, nd), no, 3, 3))  # shares sent (rows), see share()
        self.share_t = np.full((max(8, nd), no), -np.inf)
        self._shares = 0

    @property
    def oracle(self) -> bool:
        return self.cfg.mode == "oracle"

    def detect(self, t: ArrayLike, seen: ArrayLike, measured: ArrayLike) -> None:
        """Record detections: ``seen`` ``(k, nd, no)`` bool, ``measured`` ``(k, nd, no, 3)``.

        Times must not decrease from call to call (they are the simulation's clock).
        """
        if self.oracle:
            return
        seen = np.ascontiguousarray(seen, bool)
        times = np.atleast_1d(np.asarray(t, float))
        measured = np.ascontiguousarray(measured, float)
        if seen.ndim != 3 or seen.shape[1:] != self.t_last.shape or len(times) != len(seen):
            raise ValueError(f"seen must be (len(t), drones, obstacles) = ({len(times)}, "
                             f"{', '.join(map(str, self.t_last.shape))}), got {seen.shape}")  # fmt: skip
        if measured.shape != (*seen.shape, 3):
            raise ValueError(f"measured must be {(*seen.shape, 3)}, got {measured.shape}")
        _record(times, seen, measured, self.head, self.hist_t, self.hist_p, self.hist_new, self.t_last,
                self._dirty)  # fmt: skip

    def refit(self) -> None:
        """Least-squares fits of every track with new detections, by batched normal equations.

        The weighted powers are gathered by a compiled loop; the products and solves stay NumPy's
        (the fits' round-off, which their conditioning amplifies, is what the recording holds)."""
        if not self._dirty.any():
            return
        d, o = np.nonzero(self._dirty)
        w = self.cfg.max_samples
        vander, weighted = np.empty((len(d), w, 3)), np.empty((len(d), w, 3))
        active = np.empty((len(d), 3), dtype=bool)
        _vandermonde(d, o, self.t_last, self.hist_t, self.hist_p, self.hist_new, self.cfg.window,
                     self.cfg.poly_degree, vander, weighted, active)  # fmt: skip
        vt = vander.transpose(0, 2, 1)
        normal = vt @ vander + _EYE3 * ~active[:, :, None]  # unused coefficients: pinned to zero
        self.coeffs[d, o] = np.linalg.solve(normal, vt @ weighted)
        self._dirty[d, o] = False

    def own_fit(self, drone: int, obstacle: int) -> TrackFit | None:
        """The drone's own fit of an obstacle, or ``None`` if it never detected it."""
        if not np.isfinite(self.t_last[drone, obstacle]):
            return None
        self.refit()
        return TrackFit(
            self.coeffs[drone, obstacle].copy(), float(self.t_last[drone, obstacle]), self.cfg.extrapolate
        )

    def share(self, drones: ArrayLike) -> NDArray[np.int64]:
        """Keep each drone's own fits as a share to broadcast; returns their rows, which
        :meth:`receive_shares` takes (``share_coeffs[row]``, ``share_t[row]``: ``-inf`` for an
        obstacle the drone never detected)."""
        drones = np.atleast_1d(np.asarray(drones, np.int64))
        self.refit()
        first, k = self._shares, len(drones)
        while first + k > len(self.share_t):
            self.share_coeffs = np.concatenate([self.share_coeffs, np.zeros_like(self.share_coeffs)])
            self.share_t = np.concatenate([self.share_t, np.full_like(self.share_t, -np.inf)])
        self.share_coeffs[first : first + k], self.share_t[first : first + k] = (
            self.coeffs[drones],
            self.t_last[drones],
        )
        self._shares += k
        return np.arange(first, first + k)

    def receive_shares(self, drones: ArrayLike, rows: ArrayLike) -> None:
        """Shares ``rows`` arriving at ``drones``, in arrival order: each fit that rests on a newer
        detection than the one the drone holds replaces it."""
        drones, rows = np.asarray(drones, np.int64), np.asarray(rows, np.int64)
        _receive(drones, rows, self.share_coeffs, self.share_t, self.shared_coeffs, self.shared_t_last)

    def age(self, t_now: float) -> FloatArray:
        """``(nd, no)``: seconds from the detection each drone's prediction of each obstacle rests
        on (its own or a teammate's, whichever :meth:`predict_all` uses) to ``t_now``; ``inf``
        where the drone never heard of the obstacle, ``0`` in oracle mode."""
        if self.oracle:
            return np.zeros(self.t_last.shape)
        return t_now - self._resting_on()[1]

    def ages_at(self, times: ArrayLike) -> FloatArray:
        """``(k, nd, no)``: :meth:`age` at each of ``times``, counting the drone's own detections
        up to that instant only (one later in the same step does not make an earlier instant's
        track fresh); a teammate's share counts once it is held."""
        times = np.atleast_1d(np.asarray(times, float))
        if self.oracle:
            return np.zeros((len(times), *self.t_last.shape))
        held = self.hist_t[None] <= times[:, None, None, None]
        own = np.where(held, self.hist_t[None], -np.inf).max(axis=-1)
        return times[:, None, None] - np.maximum(own, self.shared_t_last[None])

    def _resting_on(self) -> tuple[NDArray[np.bool_], FloatArray]:
        """Per drone and obstacle: whether the prediction uses the teammates' shared fit (it rests
        on a newer detection than the drone's own), and that detection's time."""
        use_shared = self.shared_t_last > self.t_last
        return use_shared, np.where(use_shared, self.shared_t_last, self.t_last)

    def predict_all(
        self, t_now: float, times: ArrayLike, frame_offset: ArrayLike
    ) -> tuple[NDArray[np.bool_], FloatArray]:
        """Every drone's knowledge at once: ``times`` ``(nd, m)`` and offsets ``(nd, 3)``.

        Returns ``known (nd, no)`` and predicted centres ``(nd, no, m, 3)`` (zero where unknown).
        ``frame_offset`` is each drone's localization error (estimate minus truth), which puts
        oracle predictions into its estimated frame.
        """
        times = np.asarray(times, float)
        nd, m = times.shape
        no = self.obstacles.num
        if self.oracle:
            pos = self.obstacles.position(times.ravel()).reshape(nd, m, no, 3).transpose(0, 2, 1, 3)
            return np.ones((nd, no), dtype=bool), pos + np.asarray(frame_offset)[:, None, None, :]
        self.refit()
        known, pos = np.zeros((nd, no), dtype=bool), np.zeros((nd, no, m, 3))
        tracks = self.t_last, self.shared_t_last, self.coeffs, self.shared_coeffs
        _predict_all(t_now, np.ascontiguousarray(times), *tracks, self.cfg.forget_after, self.cfg.extrapolate,
                     known, pos)  # fmt: skip
        return known, pos

    def predict(
        self, drone: int, t_now: float, times: ArrayLike, frame_offset: ArrayLike
    ) -> tuple[NDArray[np.int64], FloatArray]:
        """One drone's known obstacles and their predicted centres: ``(ids (k,), (k, m, 3))``."""
        times = np.atleast_1d(np.asarray(times, float))
        nd = len(self.t_last)
        all_times = np.broadcast_to(times, (nd, len(times)))
        offsets = np.zeros((nd, 3))
        offsets[drone] = frame_offset
        known, pos = self.predict_all(t_now, all_times, offsets)
        ids = np.nonzero(known[drone])[0]
        return ids, pos[drone, ids]


@njit(cache=True)
def predict_track(
    d, o, t_now, offset, times, t_last, shared_t_last, coeffs, shared_coeffs, forget_after, extrapolate, pos
) -> tuple[bool, float]:
    """Drone ``d``'s prediction of obstacle ``o`` at ``offset + times`` into ``pos`` ``(len(times), 3)``,
    from the newer of its own fit and a teammate's shared one, held ``extrapolate`` s after that
    detection; returns whether the drone knows the obstacle (heard of it at most ``forget_after``
    s ago; ``pos`` is left alone otherwise) and the age of the detection."""
    shared = shared_t_last[d, o] > t_last[d, o]
    rest = shared_t_last[d, o] if shared else t_last[d, o]
    if not (np.isfinite(rest) and t_now - rest <= forget_after):
        return False, 0.0
    c = shared_coeffs[d, o] if shared else coeffs[d, o]
    for f in range(len(times)):
        dt = min(offset + times[f], rest + extrapolate) - rest
        dt2 = dt * dt
        for k in range(3):
            pos[f, k] = c[0, k] + dt * c[1, k] + dt2 * c[2, k]
    return True, t_now - rest


@njit(cache=True)
def _predict_all(
    t_now, times, t_last, shared_t_last, coeffs, shared_coeffs, forget_after, extrapolate, known, pos
):
    for d in range(t_last.shape[0]):
        for o in range(t_last.shape[1]):
            args = (t_last, shared_t_last, coeffs, shared_coeffs, forget_after, extrapolate, pos[d, o])
            known[d, o] = predict_track(d, o, t_now, 0.0, times[d], *args)[0]


@njit(cache=True)
def _record(times, seen, measured, head, hist_t, hist_p, hist_new, t_last, dirty) -> None:
    """:meth:`Perception.detect`'s ring-buffer writes, frame by frame in time order."""
    w = hist_t.shape[2]
    for k in range(seen.shape[0]):
        for d in range(seen.shape[1]):
            for o in range(seen.shape[2]):
                if not seen[k, d, o]:
                    continue
                h = head[d, o]
                # A repeated time adds no rank to the fit; remember which samples bring a new one.
                hist_new[d, o, h] = times[k] != t_last[d, o]
                hist_t[d, o, h] = times[k]
                hist_p[d, o, h] = measured[k, d, o]
                head[d, o] = (h + 1) % w
                t_last[d, o] = times[k]
                dirty[d, o] = True


@njit(cache=True)
def _receive(drones, rows, share_coeffs, share_t, shared_coeffs, shared_t_last) -> None:
    for e in range(len(drones)):
        d, row = drones[e], rows[e]
        for o in range(share_t.shape[1]):
            if share_t[row, o] > shared_t_last[d, o]:
                shared_coeffs[d, o] = share_coeffs[row, o]
                shared_t_last[d, o] = share_t[row, o]


@njit(cache=True)
def _vandermonde(
    d, o, t_last, hist_t, hist_p, hist_new, window, poly_degree, vander, weighted, active
) -> None:
    """For each track ``(d[e], o[e])``: its weighted powers 1, dt, dt^2 of the detections of the
    last ``window`` seconds (dt from the newest; columns beyond its degree zero), the weighted
    positions, and which coefficients its fit has (the degree capped by the distinct detection
    times: repeats add no rank)."""
    w = hist_t.shape[2]
    for e in range(len(d)):
        distinct = 0
        for q in range(w):
            dt = hist_t[d[e], o[e], q] - t_last[d[e], o[e]]
            use = dt >= -window
            distinct += use and hist_new[d[e], o[e], q]
            weight = 1.0 if use else 0.0
            dt = dt if use else 0.0
            vander[e, q, 0], vander[e, q, 1], vander[e, q, 2] = weight, dt * weight, dt * dt * weight
            for k in range(3):
                weighted[e, q, k] = hist_p[d[e], o[e], q, k] * weight
        degree = min(poly_degree, max(distinct, 1) - 1)
        for a in range(3):
            active[e, a] = a <= degree
            if a > degree:
                for q in range(w):
                    vander[e, q, a] = 0.0
