"""The world of one episode: drones flying committed plans, obstacles, sensing, messages, metrics.

:class:`Swarm` is the physics/scenario layer under the PettingZoo API (:mod:`primer_env.env`). It
knows nothing of agents' names or spaces: drones are indices ``0..n-1``.

One :meth:`Swarm.advance` covers ``decision_dt`` in ``substeps`` simulation steps of ``sim_dt``.
Discrete events (message arrivals, plan availability, delay-check ends) are processed first, in time
order at simulation-step resolution; they can only change a plan from its replanning point A on,
which lies after the commit, so sampling the final committed plans afterwards gives exactly what each
drone flew. Continuous quantities (positions, camera, collisions, detections, metrics) are then
computed for all substeps at once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from primer_env.config import EnvConfig
from primer_env.core.camera import attitude_from_flat
from primer_env.core.comm import MessageBus
from primer_env.core.cost import CostWeights, cos_half_angle
from primer_env.core.deconfliction import (
    COMMITTED,
    HELD_COMMITTED,
    HELD_SEQ,
    OUTCOMES,
    Deconfliction,
    PlanStatus,
)
from primer_env.core.kinematics import (
    IN_VIEW_LAST,
    SUMMARY,
    TRANSL_ANY,
    VIEWING,
    VIOLATING,
    YAW_ANY,
    substeps,
)
from primer_env.core.metrics import STALE_TRACK_AGE, EpisodeMetrics
from primer_env.core.perception import KIND_SHARE, Perception, PerceptionConfig
from primer_env.core.plan_store import sample_rows
from primer_env.core.trajectory import NUM_POS_CTRL, FlatState, Plan, Trajectory, validate_actions
from primer_env.observation import (
    FIT_TIMES,
    encode_own,
    encode_slot_groups,
    fit_ctrl,
    fit_held,
    fit_matrix,
    fit_predictions,
    yaw_rotations,
)
from primer_env.scenarios import Scenario

FloatArray = NDArray[np.float64]
_OUTCOMES = {
    PlanStatus.COMMITTED: "committed",
    PlanStatus.CONFLICT: "reverted",
    PlanStatus.LATE: "late",
}


@dataclass(frozen=True)
class DecisionContext:
    """What a drone plans from: the replanning point A (time and state) and whether it is due."""

    t_decision: float
    t_a: float
    state: FlatState
    due: bool


@dataclass
class StepResult:
    """Per-drone outcomes of one ``advance`` (arrays of length ``n``)."""

    progress: FloatArray
    arrived_now: NDArray[np.bool_]
    collision: NDArray[np.bool_]
    violation_frac: FloatArray
    fov_frac: FloatArray
    in_fov_count: NDArray[np.int64]
    transl_violation: NDArray[np.bool_]
    yaw_violation: NDArray[np.bool_]
    any_collision: bool


class Swarm:
    """The state of one episode.

    Args:
        cfg: the environment settings.
        scenario: initial conditions (drone starts and goals, obstacles).
        rng: the episode's random generator (delays, noise, localization error).
    """

    def __init__(self, cfg: EnvConfig, scenario: Scenario, rng: np.random.Generator) -> None:
        self.cfg = cfg
        self.scenario = scenario
        self.n = len(scenario.starts)
        self.obstacles = scenario.obstacles
        self.goals = scenario.goals
        self.rng = rng
        self.t = 0.0
        self.steps = 0
        self.bus = MessageBus(self.n, cfg.delta_max, rng)
        margin = cfg.drone_size + 2.0 * cfg.loc_error_bound
        self.decon = Deconfliction(self.n, margin, self.bus, cfg.deconfliction)
        hovers = [Trajectory.hover(scenario.starts[i], scenario.start_yaw[i], 0.0) for i in range(self.n)]
        self.decon.start([Plan.single(h) for h in hovers], 0.0)
        self.perception = Perception(
            self.n,
            self.obstacles,
            PerceptionConfig(mode=cfg.perception, noise_sigma=cfg.detection_noise),
        )
        self.camera = cfg.camera
        self.limits = cfg.limits
        self._limits = cfg.limits.tolerated()  # for the compiled kinematics
        self.metrics = EpisodeMetrics(self.n, self.goals, cfg.sim_dt, self.limits, CostWeights())
        # The per-step overlap test's constant.
        self._reach = np.concatenate(  # (n + m, 3): the centre gap per axis that overlaps
            [np.full((self.n, 3), cfg.drone_size), (cfg.drone_size + self.obstacles.size) / 2.0]
        )
        self.loc_error = np.zeros((self.n, 3))
        self._free_walk = np.zeros((self.n, 3))
        self._walk_sigma = cfg.loc_error_sigma * np.sqrt(cfg.sim_dt)  # per simulation step
        self.true_pos = scenario.starts.copy()
        self._goal_dist = self._goal_distance()
        self._substep_numbers = np.arange(1, cfg.substeps + 1)
        self.rot = attitude_from_flat(np.zeros((self.n, 3)), scenario.start_yaw)
        self.arrived = np.zeros(self.n, dtype=bool)
        self.last_latency = np.full(self.n, cfg.compute_latency)
        self.last_compute_time = np.zeros(self.n)
        self.last_status = np.full(self.n, int(PlanStatus.NONE))
        self._track_seq = 0
        self.wait_until = rng.integers(0, cfg.backoff_steps + 1, self.n)  # each drone's phase
        # Box sizes of every drone's obstacle, then agent entries (constant over the episode).
        self._slot_sizes = np.concatenate(
            [
                np.broadcast_to(self.obstacles.size, (self.n, self.obstacles.num, 3)),
                np.full((self.n, self.n, 3), cfg.drone_size),
            ],
            axis=1,
        )
        self._prepare_contexts()

    # -- decisions ---------------------------------------------------------------------------
    @property
    def contexts(self) -> list[DecisionContext]:
        """Every drone's decision context now (objects built on first use after each step)."""
        if self._context_list is None:
            self._context_list = [self._context(i) for i in range(self.n)]
        return self._context_list

    @property
    def due(self) -> NDArray[np.bool_]:
        """Which drones are decision-due now (the contexts' ``due`` flags as an array)."""
        return self._ctx_arrays[1]

    @property
    def t_a(self) -> FloatArray:
        """Each drone's replanning point time (the contexts' ``t_a`` as an array)."""
        return self._ctx_arrays[2]

    def decision_due(self, i: int) -> bool:
        return bool(self._due_now()[i])

    def _due_now(self) -> NDArray[np.bool_]:
        """Which drones may plan now: none in flight, not arrived, past their backoff."""
        return ~self.decon.busy_mask() & ~self.arrived & (self.steps >= self.wait_until)

    def _lookaheads(self) -> FloatArray:
        """How far ahead of a decision each drone's replanning point A lies (whole sim steps)."""
        return self.cfg.lookahead(self.last_latency)

    def _sample_committed(self, times: FloatArray, orders: int = 4) -> FloatArray:
        """Raw samples ``(orders, n, k, 4)`` of every drone's committed plan at ``times`` ``(n, k)``."""
        return self._sample(self.decon.state[:, COMMITTED], times, orders)

    def _sample(self, rows: NDArray[np.int64], times: FloatArray, orders: int) -> FloatArray:
        store = self.decon.store
        return sample_rows(store.table, store.timing, store.pieces, store.starts, store.count, rows,
                           np.ascontiguousarray(times), orders)  # fmt: skip

    def _prepare_contexts(
        self, samples: FloatArray | None = None, lookahead: FloatArray | None = None
    ) -> None:
        """Decision contexts at the current time, as arrays (:attr:`contexts` builds the objects).

        ``samples`` ``(4, n, 2, 4)``: each committed plan sampled now and at now + lookahead
        (computed here when not given), with ``lookahead`` the :meth:`_lookaheads` they used.
        """
        if lookahead is None:
            lookahead = self._lookaheads()
        if samples is None:
            times = self.t + np.stack([np.zeros(self.n), lookahead], axis=1)
            samples = self._sample_committed(times)
        due = self._due_now()
        at_a = samples[:, np.arange(self.n), due.astype(np.int64)]  # (4, n, 4): the state at A
        # Array views of the contexts, for the batched observation and the infos.
        self._ctx_arrays = (at_a, due, self.t + lookahead * due)
        self._context_list: list[DecisionContext] | None = None

    def _context(self, i: int) -> DecisionContext:
        """Drone ``i``'s context object, from the arrays of :meth:`_prepare_contexts`."""
        at_a, due, t_a = self._ctx_arrays
        raw = at_a[:, i]
        state = FlatState(raw[0, :3], raw[1, :3], raw[2, :3], float(raw[0, 3]), float(raw[1, 3]))
        return DecisionContext(self.t, float(t_a[i]), state, bool(due[i]))

    def submit(self, i: int, action: ArrayLike, latency: float, compute_time: float | None) -> bool:
        """Hand drone ``i``'s new trajectory to its deconflictor; ``False`` if it was not due (or
        already submitted one in this step)."""
        return bool(self.submit_all([i], [action], [latency], [compute_time])[0])

    def submit_all(
        self,
        drones: list[int],
        actions: list[ArrayLike],
        latencies: list[float],
        compute_times: list[float | None],
    ) -> NDArray[np.bool_]:
        """:meth:`submit` for several drones at once (distinct, in this order); returns which were
        taken."""
        if len(set(drones)) != len(drones):
            raise ValueError(f"drones must be distinct, got {list(drones)}")
        which = np.asarray(drones, dtype=np.int64)
        taken = self.due[which] & ~self.decon.busy_mask()[which]
        if taken.any():
            at_a, _, t_a = self._ctx_arrays
            idx = which[taken]
            acts = validate_actions(
                [a for a, ok in zip(actions, taken, strict=True) if ok], "actions", idx.tolist()
            )
            lat = np.asarray(latencies, float)[taken]
            states = np.ascontiguousarray(at_a[:, idx].transpose(1, 0, 2))
            self.decon.submit_actions(idx, acts, states, np.ascontiguousarray(t_a[idx]), self.t + lat, self.t)
            self.last_latency[idx] = lat
            self.last_status[idx] = int(PlanStatus.COMPUTING)
        for i, ok, compute_time in zip(drones, taken, compute_times, strict=True):
            if ok and compute_time is not None:
                self.last_compute_time[i] = compute_time
                self.metrics.record_compute_time(compute_time)
        return taken

    def fail(self, i: int, compute_time: float) -> bool:
        """Drone ``i``'s planner worked ``compute_time`` s and found no trajectory.

        The drone keeps its committed plan and is not due again before that time has passed (in
        whole steps, at least one): a planner that fails after 1 s of solving cannot have retried
        at every step meanwhile. ``False`` if the drone was not due.
        """
        if not self.due[i]:
            return False
        steps = max(1, math.ceil(compute_time / self.cfg.decision_dt - 1e-9))
        self.wait_until[i] = max(int(self.wait_until[i]), self.steps + steps)
        self.last_status[i] = int(PlanStatus.FAILED)
        self.last_compute_time[i] = compute_time
        self.metrics.record_compute_time(compute_time)
        return True

    # -- simulation --------------------------------------------------------------------------
    def advance(self) -> StepResult:
        cfg = self.cfg
        k = cfg.substeps
        # Times from integer counters: no drift of the sim clock over long episodes.
        ts = (self.steps * k + self._substep_numbers) * cfg.sim_dt
        self._run_events(ts)
        dist_before = self._goal_dist

        # The next replanning points A are sampled in the same batch (the last column).
        times = np.empty((self.n, k + 1))
        times[:, :k] = ts
        lookahead = self._lookaheads()  # no submits until the next step: valid for the contexts too
        times[:, k] = ts[-1] + lookahead
        raw_all = self._sample_committed(times)
        raw = raw_all[:, :, :k].transpose(0, 2, 1, 3)  # (4, k, n, 4)
        a, j = raw[2, ..., :3], raw[3, ..., :3]
        yaw_acc = raw[2, ..., 3]
        n, m = self.n, self.obstacles.num
        err, true_pos, obs_pos = np.empty((k, n, 3)), np.empty((k, n, 3)), np.empty((k, m, 3))
        rot = np.empty((k * n, 3, 3))
        in_view, in_range = np.zeros((k * n, m), dtype=bool), np.zeros((k * n, m), dtype=bool)
        cos_axis, integrand = np.zeros((k * n, m)), np.empty((k, n))
        do, collision = np.zeros((k, n, m), dtype=bool), np.zeros(n, dtype=bool)
        transl, yawv = np.empty((k, n), dtype=bool), np.empty((k, n), dtype=bool)
        range_any, view_any = np.empty((k, n), dtype=bool), np.empty((k, n), dtype=bool)
        summary = np.empty((n, len(SUMMARY)))
        ob, cam, bound = self.obstacles, self.camera, cfg.loc_error_bound
        walk = self.rng.normal(0.0, self._walk_sigma, (k, n, 3)) if bound > 0.0 else err
        pairs, touching = substeps(
            raw_all, ts, self._free_walk, walk, bound, ob.center, ob.gain,
            ob.offset, ob.slower, cam.tan_half_x, cam.tan_half_y, cam.depth, cos_half_angle(cfg.fov_x_deg),
            self._limits, self._reach, err, true_pos, obs_pos, rot, in_view, in_range, cos_axis, integrand,
            do, collision, transl, yawv, range_any, view_any, summary,
        )  # fmt: skip
        self.loc_error = err[-1]
        if m:
            self._detect(ts, in_view.reshape(k, n, m), obs_pos, err)

        self.metrics.record(
            ts,
            true_pos,
            a,
            j,
            transl,
            yawv,
            yaw_acc,
            range_any,
            view_any,
            integrand,
            pairs,
            touching,
            self._stale_collisions(do, ts),
        )
        arrived_now = self._arrivals(ts, true_pos)

        self.t = float(ts[-1])
        self.steps += 1
        self.true_pos = true_pos[-1]
        self._goal_dist = self._goal_distance()  # the next step's distance before
        self.rot = rot[(k - 1) * n :]
        self._share_tracks()
        self._prepare_contexts(raw_all[:, :, k - 1 :], lookahead)
        return StepResult(
            progress=dist_before - self._goal_dist,
            arrived_now=arrived_now,
            collision=collision,
            violation_frac=summary[:, VIOLATING] / k,
            fov_frac=summary[:, VIEWING] / k,
            in_fov_count=summary[:, IN_VIEW_LAST].astype(np.int64),
            transl_violation=summary[:, TRANSL_ANY] > 0,
            yaw_violation=summary[:, YAW_ANY] > 0,
            any_collision=bool(collision.any()),
        )

    def _stale_collisions(self, do: NDArray[np.bool_], ts: FloatArray) -> int:
        """How many of the drone-obstacle overlaps ``do`` ``(k, n, m)`` at the samples ``ts``
        involve a track older than :data:`STALE_TRACK_AGE` at that sample. Each sample has its
        own age: a detection later in the step does not make an earlier overlap fresh. (A share
        delivered during the step counts from its start: the step's messages are delivered
        before its samples are drawn.)"""
        if not do.any():
            return 0
        stale = self.perception.ages_at(ts) > STALE_TRACK_AGE  # inf where never detected: stale
        return int((do & stale).sum())

    def _goal_distance(self) -> FloatArray:
        gap = self.true_pos - self.goals
        return np.sqrt((gap * gap).sum(axis=1))

    def _run_events(self, ts: FloatArray) -> None:
        """The step's message deliveries and replanning cycles (:meth:`Deconfliction.run`)."""
        outcomes, shares = self.decon.run(
            ts,
            steps=self.steps,
            last_status=self.last_status,
            wait_until=self.wait_until,
            backoff_steps=self.cfg.backoff_steps,
        )
        for status, count in zip(OUTCOMES, outcomes.tolist(), strict=True):
            if count:
                self.metrics.record_outcome(_OUTCOMES[status], count)
        shares = shares[shares[:, 1] == KIND_SHARE]
        if len(shares):
            self.perception.receive_shares(shares[:, 0], shares[:, 2])

    def _detect(self, ts: FloatArray, seen: NDArray[np.bool_], obs_pos: FloatArray, err: FloatArray) -> None:
        if self.perception.oracle or not seen.any():
            return
        # Camera frames come at detection_rate; metrics still use every simulation step.
        every = round(1.0 / (self.cfg.detection_rate * self.cfg.sim_dt))
        frame = (self.steps * self.cfg.substeps + self._substep_numbers) % every == 0
        seen = seen & frame[:, None, None]
        if not seen.any():
            return
        measured = obs_pos[:, None] + err[:, :, None]  # in each drone's estimated frame
        measured[seen] += self.rng.normal(0.0, self.cfg.detection_noise, (int(seen.sum()), 3))
        self.perception.detect(ts, seen, measured)

    def _share_tracks(self) -> None:
        """Every ``share_period``, drones that detected something since broadcast their tracks."""
        if not self.cfg.share_obstacles or self.perception.oracle or self.n == 1 or not self.obstacles.num:
            return
        every = max(1, round(self.cfg.share_period / self.cfg.decision_dt))
        if self.steps % every:
            return
        senders = np.nonzero(self.perception.t_last.max(axis=1) > self.t - self.cfg.share_period - 1e-9)[0]
        if len(senders):
            seqs = self._track_seq + 1 + np.arange(len(senders))
            self._track_seq += len(senders)
            self.bus.send_many(self.t, senders, KIND_SHARE, seqs, self.perception.share(senders))

    def _arrivals(self, ts: FloatArray, true_pos: FloatArray) -> NDArray[np.bool_]:
        tol = self.cfg.goal_tolerance
        gap = true_pos - self.goals[None]
        close = (gap * gap).sum(axis=-1) <= tol * tol  # (k, n)
        now = np.zeros(self.n, dtype=bool)
        near = ~self.arrived & close.any(axis=0)
        if not near.any():
            return now
        ends = self.decon.store.end_points(self.decon.state[:, COMMITTED])
        plan_ok = np.linalg.norm(ends - self.goals, axis=1) <= tol
        for i in np.nonzero(near & plan_ok)[0]:
            self.arrived[i] = now[i] = True
            self.metrics.record_arrival(int(i), float(ts[np.argmax(close[:, i])]))
            if self.decon.abandon(int(i), float(ts[-1])) is not None:
                self.last_status[i] = int(PlanStatus.ABANDONED)
        return now

    # -- observation -------------------------------------------------------------------------
    def _observed_sizes(self, age: FloatArray) -> FloatArray:
        """Box edges of every slot entry ``(n, m + n, 3)``: the true ones, the obstacles' grown by
        ``2 * track_growth * age``, ``age`` ``(n, m)`` being the time since the detection the
        drone's prediction rests on (0 where it knows none; fresh tracks are what the experts'
        margin covers)."""
        growth, m = self.cfg.track_growth, self.obstacles.num
        if not growth or not m:
            return self._slot_sizes
        sizes = self._slot_sizes.copy()
        sizes[:, :m] += 2.0 * growth * age[..., None]
        return sizes

    def observe_all(self, max_obstacles: int, max_agents: int) -> dict[str, FloatArray]:
        """Every drone's observation, stacked: each entry has a leading axis of ``n``."""
        n, m = self.n, self.obstacles.num
        at_a, due, t_a = self._ctx_arrays
        p, yaw = at_a[0, :, :3], at_a[0, :, 3]

        # Entries of the obstacles, then of the other drones, as fitted control points.
        ctrl = np.zeros((n, m + n, NUM_POS_CTRL, 3))
        valid = np.zeros((n, m + n), dtype=bool)
        perc, age = self.perception, np.zeros((n, m))
        if perc.oracle:
            valid[:, :m], predicted = perc.predict_all(self.t, t_a[:, None] + FIT_TIMES, self.loc_error)
            ctrl[:, :m] = fit_ctrl(predicted)
        else:
            perc.refit()
            tracks = perc.t_last, perc.shared_t_last, perc.coeffs, perc.shared_coeffs
            settings = perc.cfg.forget_after, perc.cfg.extrapolate
            fit_predictions(self.t, t_a, FIT_TIMES, fit_matrix(), *tracks, *settings, ctrl, valid, age)
        # The others' committed plans as each drone holds them, at its own A.
        store, held = self.decon.store, self.decon.held
        fit_held(held[:, :, HELD_SEQ], held[:, :, HELD_COMMITTED], t_a, fit_matrix(), FIT_TIMES, store.table,
                 store.timing, store.pieces, store.starts, store.count, ctrl, valid, m)  # fmt: skip
        rot = yaw_rotations(yaw)  # every drone's frame f, shared by the encoders
        groups = [(m, max_obstacles, "obstacles"), (n, max_agents, "agents")]
        (obstacles, obstacles_mask), (agent_slots, agents_mask) = encode_slot_groups(
            ctrl, valid, self._observed_sizes(age), p, rot, groups
        )
        own = encode_own(p, at_a[1, :, :3], at_a[2, :, :3], yaw, at_a[1, :, 3], self.goals, due, rot)
        return {
            "own": own,
            "obstacles": obstacles,
            "obstacles_mask": obstacles_mask,
            "agents": agent_slots,
            "agents_mask": agents_mask,
        }
