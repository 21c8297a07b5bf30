"""Robust MADER deconfliction: check, publish candidate, delay check, commit or revert.

Every drone runs the same replanning cycle, on the simulation clock:

1. The planner is given the replanning point A (time ``t_A``) and returns a trajectory from A; it
   becomes *available* after the planner's compute latency (:meth:`Deconfliction.submit`).
2. *Check*: the candidate plan (the committed plan until ``t_A``, the new trajectory after) is tested
   against every trajectory received from the others so far, committed and candidate. A conflict
   reverts (status ``CONFLICT``); a plan available after ``t_A`` is discarded (``LATE``).
3. Otherwise it is broadcast as a candidate and the drone enters the *delay check* for
   ``delta_max``: every trajectory that arrives meanwhile is checked too; a conflict reverts.
4. *Commit* at the end of the window if ``t <= t_A`` (else ``LATE``), and broadcast the committed plan.
   A drone that reverts a published candidate broadcasts its committed plan again, so the others
   stop avoiding the dropped candidate (otherwise stale candidates would block space forever).

Every broadcast carries the sender's committed plan as well as its candidate, so a receiver only
keeps the newest message per sender (by sequence number) and still knows every trajectory the sender
may fly: its committed plan, or the candidate if that gets committed later. With delays bounded by
``delta_max`` at least one of two drones whose candidates conflict sees the other's candidate during
its check or delay check, and the committed plans are pairwise conflict-free (the Robust MADER
argument). Conflict tests are conservative (see :mod:`primer_env.core.collision`) and inflated by
the drone size and both drones' localization-error bounds.

**How it runs.** The whole swarm's cycles are one :class:`Deconfliction`: drone states, what each
drone holds of the others (the inbox) and the message bus (:mod:`primer_env.core.comm`) are arrays,
plans are rows of a :class:`~primer_env.core.plan_store.PlanStore`, and one compiled call
(:meth:`Deconfliction.run`) processes a step's events, in time order and drone by drone, exactly as
one drone object per message would. The random delays and back-offs are drawn from the episode's
generator inside that call, in the order the events happen.

With ``enabled=False`` a plan is committed as soon as it is available (if not late), unchecked.
"""

from __future__ import annotations

import time
from enum import IntEnum

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from primer_env.core import comm
from primer_env.core.collision import bounds_meet, boxes_meet
from primer_env.core.comm import MessageBus
from primer_env.core.plan_store import PlanStore, submit_many
from primer_env.core.trajectory import START_POS, START_YAW, Plan, Trajectory, table_matrix

#: Tolerance (s) of the event-time tests. Event times are sums of floats (decision time + latency,
#: then + delta_max) while the simulation's substep times come from integer counters, so an event
#: due exactly at a substep can land 1e-17 s after it; without the tolerance it would be handled
#: one substep late, and a plan committing at the end of a step would cost its drone a step.
EVENT_TOL = 1e-9

#: The plan store's first room, in rows per drone: compaction runs when the store is full and at
#: most a quarter of it is alive, so the room sets how often it runs (a drone writes two rows a
#: cycle and keeps a few alive); 64 rows make it every few dozen steps, for a few MB at 32 drones.
STORE_ROWS_PER_DRONE = 64

FloatArray = NDArray[np.float64]


class PlanStatus(IntEnum):
    """Outcome of a drone's latest replanning cycle (numeric in the env's infos)."""

    NONE = 0  #: no plan submitted yet
    COMPUTING = 1  #: the planner is still working (plan not available yet)
    DELAY_CHECK = 2  #: published as candidate, waiting out delta_max
    COMMITTED = 3
    CONFLICT = 4  #: reverted: conflicts with another drone's trajectory
    LATE = 5  #: discarded: not committed before the drone passed A
    FAILED = 6  #: the planner spent its compute time and returned no trajectory (measured latency)
    ABANDONED = 7  #: dropped in flight: the drone arrived on its committed plan meanwhile


_COMPUTING, _DELAY_CHECK = int(PlanStatus.COMPUTING), int(PlanStatus.DELAY_CHECK)  # as plain ints for NumPy

#: ``kind`` of a trajectory message on the bus: columns ``a``, ``b`` hold the committed and the
#: candidate plan's table rows (``-1``: no candidate).
KIND_TRAJECTORY = 1
#: Columns of a drone's float state, of its integer state, and of an inbox entry.
T_AVAIL, T_A, T_COMMIT = range(3)
STATUS, SEQ, COMMITTED, CANDIDATE, CHECK, TESTS = range(6)
HELD_SEQ, HELD_COMMITTED, HELD_CANDIDATE = range(3)
_NONE = -1


class Deconfliction:
    """The Robust MADER cycles of ``num_drones`` drones sharing one message bus.

    Args:
        num_drones: the drones (nodes ``0..n-1`` of ``bus``).
        margin: centre-to-centre clearance per axis that counts as a conflict
            (drone size plus both localization-error bounds).
        bus: the message bus; its ``delta_max`` is also the delay-check length.
        enabled: run the check and delay check (``False``: commit unchecked).
    """

    def __init__(self, num_drones: int, margin: ArrayLike, bus: MessageBus, enabled: bool = True) -> None:
        self.n = num_drones
        self.margin = np.broadcast_to(np.asarray(margin, float), (3,)).copy()
        self.bus = bus
        self.delta_max = bus.delta_max
        self.enabled = enabled
        self.store = PlanStore(rows=STORE_ROWS_PER_DRONE * num_drones)
        self.times = np.full((num_drones, 3), np.inf)
        self.state = np.full((num_drones, 6), _NONE, dtype=np.int64)
        self.state[:, STATUS] = PlanStatus.NONE
        self.state[:, [SEQ, TESTS]] = 0
        self.held = np.full((num_drones, num_drones, 3), _NONE, dtype=np.int64)
        #: Wall-clock seconds spent in conflict tests (check and delay check) and the plans
        #: submitted, per drone: benchmarks report their ratio. A compiled call's time is shared
        #: among the drones by the number of plans each of them tested in it.
        self.check_seconds = np.zeros(num_drones)
        self.submitted = np.zeros(num_drones, dtype=np.int64)
        self._scratch_t = self._scratch = self._objects = np.zeros((0, 3))  # sized to the bus in run

    # -- per drone -----------------------------------------------------------------------------
    def busy(self, i: int) -> bool:
        """Whether drone ``i`` has a plan in flight (computing or delay-checking)."""
        return bool(self.busy_mask()[i])

    def busy_mask(self) -> NDArray[np.bool_]:
        """:meth:`busy` of every drone, as an array."""
        status = self.state[:, STATUS]
        return (status == _COMPUTING) | (status == _DELAY_CHECK)

    def committed(self, i: int) -> Plan:
        return self.store.plan(int(self.state[i, COMMITTED]))

    def candidate(self, i: int) -> Plan | None:
        """The plan drone ``i`` is delay-checking (published as candidate), if any."""
        if self.state[i, STATUS] != PlanStatus.DELAY_CHECK:
            return None
        return self.store.plan(int(self.state[i, CANDIDATE]))

    def held_plans(self, i: int) -> dict[int, tuple[Plan, Plan | None]]:
        """What drone ``i`` holds from each other drone: ``{sender: (committed, candidate)}``."""
        plan, out = self.store.plan, {}
        for s in np.nonzero(self.held[i, :, HELD_SEQ] >= 0)[0].tolist():
            committed, cand = (int(x) for x in self.held[i, s, [HELD_COMMITTED, HELD_CANDIDATE]])
            out[s] = (plan(committed), None if cand < 0 else plan(cand))
        return out

    # -- lifecycle -----------------------------------------------------------------------------
    def start(self, plans: list[Plan], t: float) -> None:
        """Every drone adopts its plan as committed at ``t`` and announces it; the announcements
        are delivered at once (everyone knows the start)."""
        for i, plan in enumerate(plans):
            self.state[i, COMMITTED] = self.store.add(plan)
            self.state[i, STATUS] = PlanStatus.NONE
            self.state[i, SEQ] += 1
            self.bus.send(
                t, i, KIND_TRAJECTORY, int(self.state[i, SEQ]), int(self.state[i, COMMITTED]), _NONE
            )
        bus = self.bus
        out_t, out = np.zeros((len(bus), 2)), np.zeros((len(bus), len(comm.COLUMNS)), np.int64)
        _deliver_all(self.held, bus.times, bus.ints, bus.state, bus.earliest, out_t, out)

    def submit(self, i: int, traj: Trajectory, t_a: float, t_avail: float, t_decision: float) -> None:
        """A new trajectory of drone ``i`` from A (time ``t_a``), decided at ``t_decision``,
        available at ``t_avail``."""
        self._check_idle(i)
        # The committed plan cannot change while the drone computes: the candidate is known now.
        candidate = self.committed(i).then(traj, t_a, t_decision)
        self._computing(i, self.store.add(candidate), self.store.add(traj), t_a, t_avail)

    def submit_actions(
        self, drones: NDArray[np.int64], actions: FloatArray, states: FloatArray, t_a: FloatArray,
        t_avail: FloatArray, t_decision: float,
    ) -> None:  # fmt: skip
        """:meth:`submit` for several drones at once, from valid ``actions`` ``(k, 22)`` and each
        drone's state at A (``states``: the raw samples ``(k, 4, 4)`` there); the trajectories and
        candidates are built in the store by one compiled call, without Python objects."""
        busy = self.busy_mask()[drones]
        if busy.any():
            self._check_idle(int(drones[np.argmax(busy)]))
        store = self.store
        if store.used[1] + 2 * len(drones) > len(store.count):
            self._compact()
        store.reserve(len(drones), 2 * len(drones))
        rows = np.empty((len(drones), 2), dtype=np.int64)
        submit_many(
            actions, states, t_a, t_decision, self.state[drones, COMMITTED], rows, store.bezier,
            table_matrix(), START_POS, START_YAW, store.table, store.ctrl, store.yaw, store.timing,
            store.pieces, store.starts, store.count, store.used, store.bounds, store.span, store.box_t,
            store.box,
        )  # fmt: skip
        self.state[drones, CANDIDATE], self.state[drones, CHECK] = rows[:, 0], rows[:, 1]
        self.times[drones, T_AVAIL], self.times[drones, T_A] = t_avail, t_a
        self.state[drones, STATUS] = PlanStatus.COMPUTING
        self.submitted[drones] += 1

    def _check_idle(self, i: int) -> None:
        if self.busy(i):
            raise RuntimeError(f"drone {i} already has a plan in flight")

    def _computing(self, i: int, candidate: int, check: int, t_a: float, t_avail: float) -> None:
        self.state[i, CANDIDATE], self.state[i, CHECK] = candidate, check
        self.times[i, T_AVAIL], self.times[i, T_A] = t_avail, t_a
        self.state[i, STATUS] = PlanStatus.COMPUTING
        self.submitted[i] += 1

    def _compact(self) -> None:
        """Drop the store's rows that nothing refers to any more, when at most a quarter of it is
        alive (else the store grows): compaction then comes after at least three times as many new
        rows as it kept, so its cost per row stays bounded."""
        bus = self.bus
        pending = bus.ints[: bus.state[comm.SIZE]]
        pending = pending[pending[:, comm.KIND] == KIND_TRAJECTORY][:, [comm.A, comm.B]]
        live = np.concatenate([
            self.state[:, [COMMITTED, CANDIDATE, CHECK]].ravel(),
            self.held[:, :, [HELD_COMMITTED, HELD_CANDIDATE]].ravel(),
            pending.ravel(),
        ])  # fmt: skip
        if len(np.unique(live[live >= 0])) > len(self.store.count) // 4:
            return
        row_map = np.append(self.store.compact(live), -1)  # index -1 (no row) stays -1
        for arr, cols in (
            (self.state, [COMMITTED, CANDIDATE, CHECK]),
            (self.held, [HELD_COMMITTED, HELD_CANDIDATE]),
        ):
            arr[..., cols] = row_map[arr[..., cols]]
        mine = bus.ints[: bus.state[comm.SIZE], comm.KIND] == KIND_TRAJECTORY
        for col in (comm.A, comm.B):
            bus.ints[: bus.state[comm.SIZE], col][mine] = row_map[bus.ints[: bus.state[comm.SIZE], col][mine]]

    def run(
        self,
        ts: FloatArray,
        *,
        steps: int = 0,
        last_status: NDArray[np.int64] | None = None,
        wait_until: NDArray[np.int64] | None = None,
        backoff_steps: int = 0,
    ) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """Process every event due by each of the times ``ts`` (one simulation step's substeps).

        At each time, drone by drone: the messages due are delivered, then the drone's timers run.
        A finished cycle sets ``last_status``; a reverted or late one also makes the drone wait
        ``1 + rng.integers(0, backoff_steps + 1)`` steps from ``steps`` (``wait_until``), ``rng``
        being the bus's generator.

        Returns the finished cycles per :data:`OUTCOMES` entry and the other messages delivered,
        rows ``(receiver, kind, a)`` in arrival order.
        """
        n, bus, table = self.n, self.bus, self.store
        # Room for every broadcast the call can make: a drone's cycle publishes its candidate and
        # then commits or reverts (two broadcasts), and no new cycle starts within a call.
        bus.reserve(2 * n)
        if len(self._scratch) < len(bus.times):
            self._scratch_t = np.zeros((len(bus.times), 2))
            self._scratch = np.zeros((len(bus.times), len(comm.COLUMNS)), dtype=np.int64)
            self._objects = np.zeros((len(bus.times), 3), dtype=np.int64)
        last_status = np.zeros(n, np.int64) if last_status is None else last_status
        wait_until = np.zeros(n, np.int64) if wait_until is None else wait_until
        outcomes = np.zeros(len(OUTCOMES), dtype=np.int64)
        scratch_t, scratch, objects = self._scratch_t, self._scratch, self._objects
        tests_before = self.state[:, TESTS].copy()
        started = time.perf_counter()
        count = _run(
            ts, self.times, self.state, self.held, self.margin,
            self.delta_max, self.enabled, table.bounds, table.span, table.box_t, table.box,
            bus.times, bus.ints, bus.state, bus.earliest, bus.delays, bus.rng,
            steps, last_status, wait_until, backoff_steps, scratch_t, scratch, outcomes, objects,
        )  # fmt: skip
        spent = time.perf_counter() - started
        tests = self.state[:, TESTS] - tests_before
        total = int(tests.sum())
        if total:
            self.check_seconds += tests * (spent / total)
        return outcomes, objects[:count].copy()

    def abandon(self, i: int, t: float) -> PlanStatus | None:
        """Drop drone ``i``'s plan in flight at ``t`` (a published candidate is reverted, so the
        others stop avoiding it); ``ABANDONED``, or ``None`` when there was none. A drone that has
        arrived on its committed plan stops planning, and a plan it had in flight must not fly it
        away."""
        if not self.busy(i):
            return None
        self.bus.reserve(1)
        bus = self.bus
        _abandon(
            i,
            t,
            self.times,
            self.state,
            bus.times,
            bus.ints,
            bus.state,
            bus.earliest,
            bus.delays,
            self.delta_max,
            bus.rng,
        )
        return PlanStatus.ABANDONED


#: The finished cycles :meth:`Deconfliction.run` counts, in the order of its counts.
OUTCOMES = (PlanStatus.COMMITTED, PlanStatus.CONFLICT, PlanStatus.LATE)


# -- the compiled cycle ------------------------------------------------------------------------
@njit(cache=True)
def _finish(times, state, i, status) -> int:
    state[i, STATUS] = status
    state[i, CANDIDATE] = _NONE
    state[i, CHECK] = _NONE
    times[i, T_AVAIL] = times[i, T_A] = times[i, T_COMMIT] = np.inf
    return status


@njit(cache=True)
def _broadcast(
    times, state, i, t, candidate, b_times, b_ints, b_state, b_next, delays, delta_max, rng
) -> None:
    state[i, SEQ] += 1
    comm.send(b_times, b_ints, b_state, b_next, delays, delta_max, rng, t, i, KIND_TRAJECTORY, state[i, SEQ],
              state[i, COMMITTED], candidate)  # fmt: skip


@njit(cache=True)
def _abandon(i, t, times, state, b_times, b_ints, b_state, b_next, delays, delta_max, rng) -> None:
    published = state[i, STATUS] == PlanStatus.DELAY_CHECK
    _finish(times, state, i, PlanStatus.ABANDONED)
    if published:
        _broadcast(times, state, i, t, _NONE, b_times, b_ints, b_state, b_next, delays, delta_max, rng)


@njit(cache=True)
def _next_event(times, state, b_next) -> float:
    t_next = b_next[0]
    for i in range(len(state)):
        if state[i, STATUS] == PlanStatus.COMPUTING:
            t_next = min(t_next, times[i, T_AVAIL])
        elif state[i, STATUS] == PlanStatus.DELAY_CHECK:
            t_next = min(t_next, times[i, T_COMMIT])
    return t_next


@njit(cache=True)
def _set_status(i, status, steps, last_status, wait_until, backoff_steps, outcomes, rng) -> None:
    last_status[i] = status
    if status == PlanStatus.COMMITTED:
        outcomes[0] += 1
    elif status == PlanStatus.CONFLICT:
        outcomes[1] += 1
    else:
        outcomes[2] += 1
    if (status == PlanStatus.CONFLICT or status == PlanStatus.LATE) and backoff_steps:
        wait_until[i] = steps + 1 + rng.integers(0, backoff_steps + 1)


@njit(cache=True)
def _store(held, entries, e) -> None:
    """Keep delivered trajectory message ``entries[e]`` if it is newer than what its receiver
    holds from its sender (messages overtake each other: the sequence number decides)."""
    r, s, seq = entries[e, comm.RECEIVER], entries[e, comm.SENDER], entries[e, comm.SEQ]
    if held[r, s, HELD_SEQ] < seq:
        held[r, s, HELD_SEQ] = seq
        held[r, s, HELD_COMMITTED] = entries[e, comm.A]
        held[r, s, HELD_CANDIDATE] = entries[e, comm.B]


@njit(cache=True)
def _deliver(
    t, times, state, held, margin, delta_max, bounds, span, box_t, box, b_times, b_ints, b_state, b_next,
    delays, rng, steps, last_status, wait_until, backoff_steps, scratch_t, scratch, outcomes, objects, count,
) -> int:  # fmt: skip
    """Deliver every message due by ``t``; returns the other kinds' deliveries so far."""
    # Everything due is taken off first: a zero-delay message sent while these are handled arrives
    # with the next delivery, as it would with one drone object per message.
    due = comm.pop_due(b_times, b_ints, b_state, b_next, t + EVENT_TOL, scratch_t, scratch)
    for e in range(due):
        r, kind = scratch[e, comm.RECEIVER], scratch[e, comm.KIND]
        if kind != KIND_TRAJECTORY:
            objects[count, 0], objects[count, 1], objects[count, 2] = r, kind, scratch[e, comm.A]
            count += 1
            continue
        # _store's test, written out (a call with arrays costs reference counting per message).
        s, seq = scratch[e, comm.SENDER], scratch[e, comm.SEQ]
        if held[r, s, HELD_SEQ] < seq:
            held[r, s, HELD_SEQ] = seq
            held[r, s, HELD_COMMITTED] = scratch[e, comm.A]
            held[r, s, HELD_CANDIDATE] = scratch[e, comm.B]
        if state[r, STATUS] != PlanStatus.DELAY_CHECK:
            continue
        check, hit = state[r, CHECK], False
        for plan in (scratch[e, comm.A], scratch[e, comm.B]):  # the message's plans, as in _advance
            if plan >= 0 and not hit:
                state[r, TESTS] += 1
                hit = bounds_meet(bounds, check, plan, margin) and boxes_meet(
                    span, box_t, box, check, plan, margin
                )
        if hit:
            _finish(times, state, r, PlanStatus.CONFLICT)
            _broadcast(times, state, r, t, _NONE, b_times, b_ints, b_state, b_next, delays, delta_max, rng)
            _set_status(r, PlanStatus.CONFLICT, steps, last_status, wait_until, backoff_steps, outcomes, rng)
    return count


@njit(cache=True)
def _advance(
    i, t, times, state, held, margin, delta_max, enabled, bounds, span, box_t, box,
    b_times, b_ints, b_state, b_next, delays, rng,
) -> int:  # fmt: skip
    """Run drone ``i``'s timers at ``t``; the status its cycle finished with, or ``-1``."""
    if state[i, STATUS] == PlanStatus.COMPUTING and t >= times[i, T_AVAIL] - EVENT_TOL:
        if t > times[i, T_A] + EVENT_TOL:
            return _finish(times, state, i, PlanStatus.LATE)
        if not enabled:
            state[i, COMMITTED] = state[i, CANDIDATE]
            _finish(times, state, i, PlanStatus.COMMITTED)
            _broadcast(times, state, i, t, _NONE, b_times, b_ints, b_state, b_next, delays, delta_max, rng)
            return PlanStatus.COMMITTED
        # The check: the new part against every plan the drone holds (the tests are written out
        # here and in _deliver: a call with arrays costs reference counting per test).
        check = state[i, CHECK]
        for s in range(len(state)):
            if held[i, s, HELD_SEQ] < 0:
                continue
            for plan in (held[i, s, HELD_COMMITTED], held[i, s, HELD_CANDIDATE]):
                if plan < 0:
                    continue
                state[i, TESTS] += 1
                if bounds_meet(bounds, check, plan, margin) and boxes_meet(
                    span, box_t, box, check, plan, margin
                ):
                    return _finish(times, state, i, PlanStatus.CONFLICT)
        state[i, STATUS] = PlanStatus.DELAY_CHECK
        times[i, T_COMMIT] = t + delta_max
        _broadcast(
            times, state, i, t, state[i, CANDIDATE], b_times, b_ints, b_state, b_next, delays, delta_max, rng
        )
    if state[i, STATUS] == PlanStatus.DELAY_CHECK and t >= times[i, T_COMMIT] - EVENT_TOL:
        if t > times[i, T_A] + EVENT_TOL:
            status = PlanStatus.LATE  # reverted: the others are told below
        else:
            state[i, COMMITTED] = state[i, CANDIDATE]
            status = PlanStatus.COMMITTED
        _finish(times, state, i, status)
        _broadcast(times, state, i, t, _NONE, b_times, b_ints, b_state, b_next, delays, delta_max, rng)
        return status
    return _NONE


@njit(cache=True)
def _run(
    ts, times, state, held, margin, delta_max, enabled, bounds, span, box_t, box,
    b_times, b_ints, b_state, b_next, delays, rng, steps, last_status, wait_until, backoff_steps,
    scratch_t, scratch, outcomes, objects,
) -> int:  # fmt: skip
    """The events of one step (see :meth:`Deconfliction.run`); returns the other deliveries."""
    count = 0
    t_next = _next_event(times, state, b_next)
    for tk in ts:
        due = tk + EVENT_TOL
        if t_next > due:
            continue
        # Drone by drone, delivering in between (and once after the last): a zero-delay message
        # sent by one drone is seen by the next one within the same simulation step.
        for i in range(len(state) + 1):
            if b_next[0] <= due:
                count = _deliver(
                    tk, times, state, held, margin, delta_max, bounds, span, box_t, box, b_times, b_ints,
                    b_state, b_next, delays, rng, steps, last_status, wait_until, backoff_steps, scratch_t,
                    scratch, outcomes, objects, count,
                )  # fmt: skip
            if i == len(state):
                break
            status = state[i, STATUS]
            if status == PlanStatus.COMPUTING:
                event = times[i, T_AVAIL]
            elif status == PlanStatus.DELAY_CHECK:
                event = times[i, T_COMMIT]
            else:
                continue
            if event <= due:
                result = _advance(
                    i, tk, times, state, held, margin, delta_max, enabled, bounds, span, box_t, box,
                    b_times, b_ints, b_state, b_next, delays, rng,
                )  # fmt: skip
                if result != _NONE:
                    _set_status(i, result, steps, last_status, wait_until, backoff_steps, outcomes, rng)
        t_next = _next_event(times, state, b_next)
    return count


@njit(cache=True)
def _deliver_all(held, b_times, b_ints, b_state, b_next, scratch_t, scratch) -> None:
    """Store every pending trajectory message (the start announcements)."""
    due = comm.pop_due(b_times, b_ints, b_state, b_next, np.inf, scratch_t, scratch)
    for e in range(due):
        if scratch[e, comm.KIND] == KIND_TRAJECTORY:
            _store(held, scratch, e)
