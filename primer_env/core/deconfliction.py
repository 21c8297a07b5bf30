"""Robust MADER deconfliction: check, publish candidate, delay check, commit or revert.

One :class:`Deconflictor` runs per drone. A replanning cycle, on the simulation clock:

1. The planner is given the replanning point A (time ``t_A``) and returns a trajectory from A; it
   becomes *available* after the planner's compute latency (:meth:`Deconflictor.submit`).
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

With ``enabled=False`` a plan is committed as soon as it is available (if not late), unchecked.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from numpy.typing import ArrayLike

from primer_env.core.collision import (
    SweptBoxes,
    bounds_meet,
    conflict,
    plan_bounds,
    plan_boxes,
    trajectory_bounds,
    trajectory_boxes,
)
from primer_env.core.comm import Message, MessageBus
from primer_env.core.trajectory import Plan, Trajectory

#: Tolerance (s) of the event-time tests. Event times are sums of floats (decision time + latency,
#: then + delta_max) while the simulation's substep times come from integer counters, so an event
#: due exactly at a substep can land 1e-17 s after it; without the tolerance it would be handled
#: one substep late, and a plan committing at the end of a step would cost its drone a step.
EVENT_TOL = 1e-9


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


@dataclass(frozen=True)
class TrajectoryMessage:
    """What a drone broadcasts: its committed plan and, while delay-checking, its candidate plan."""

    committed: Plan
    candidate: Plan | None
    t_from: float  # candidate differs from the committed plan only from here (t_A)


class Deconflictor:
    """The per-drone Robust MADER state machine.

    Args:
        index: this drone's node index on the bus.
        margin: centre-to-centre clearance per axis that counts as a conflict
            (drone size plus both localization-error bounds).
        delta_max: the communication delay bound used for the delay check, in seconds.
        enabled: run the check and delay check (``False``: commit unchecked).
    """

    def __init__(self, index: int, margin: ArrayLike, delta_max: float, enabled: bool = True) -> None:
        self.index = index
        self.margin = np.broadcast_to(np.asarray(margin, float), (3,)).copy()
        self._margin_tuple = tuple(self.margin.tolist())
        self.delta_max = float(delta_max)
        self.enabled = enabled
        self.committed: Plan | None = None
        self.status = PlanStatus.NONE
        self.received: dict[int, tuple[int, TrajectoryMessage]] = {}
        self._seq = 0
        self._new: Trajectory | None = None
        self._candidate: Plan | None = None
        self._candidate_boxes: SweptBoxes | None = None
        self._t_avail = np.inf
        self._t_a = np.inf
        self._t_commit = np.inf
        self._t_decision = 0.0
        self._checked: dict[int, Plan] = {}
        self.t_status = 0.0  # sim time of the last status change
        #: Wall-clock seconds spent in conflict tests (check and delay check) and the number of
        #: plans submitted, over this deconflictor's life: benchmarks report their ratio.
        self.check_seconds = 0.0
        self.submitted = 0

    # -- lifecycle ---------------------------------------------------------------------------
    def start(self, plan: Plan, t: float, bus: MessageBus) -> None:
        """Adopt ``plan`` as committed at time ``t`` and announce it."""
        self.committed = plan
        self.status = PlanStatus.NONE
        self._broadcast(t, bus, None)

    @property
    def busy(self) -> bool:
        """Whether a plan is in flight (computing or delay-checking)."""
        return self.status in (PlanStatus.COMPUTING, PlanStatus.DELAY_CHECK)

    @property
    def candidate(self) -> Plan | None:
        """The plan being delay-checked (published as candidate), if any."""
        return self._candidate if self.status == PlanStatus.DELAY_CHECK else None

    def submit(self, traj: Trajectory, t_a: float, t_avail: float, t_decision: float) -> None:
        """A new trajectory from A (time ``t_a``), decided at ``t_decision``, available at ``t_avail``."""
        if self.busy:
            raise RuntimeError(f"drone {self.index} already has a plan in flight")
        self._new = traj
        self._t_decision = float(t_decision)
        self._t_a = float(t_a)
        self._t_avail = float(t_avail)
        self.status = PlanStatus.COMPUTING
        self.submitted += 1

    def abandon(self, t: float, bus: MessageBus) -> PlanStatus | None:
        """Drop the plan in flight at ``t`` (a published candidate is reverted, so the others stop
        avoiding it); ``ABANDONED``, or ``None`` when there was none. A drone that has arrived on
        its committed plan stops planning, and a plan it had in flight must not fly it away."""
        if self.status == PlanStatus.COMPUTING:
            return self._finish(PlanStatus.ABANDONED, t)
        if self.status == PlanStatus.DELAY_CHECK:
            return self._revert(t, bus, PlanStatus.ABANDONED)
        return None

    # -- events ------------------------------------------------------------------------------
    def receive(self, msg: Message, t: float, bus: MessageBus) -> PlanStatus | None:
        """Store a trajectory message arriving at ``t``; during the delay check, test it.

        Returns ``CONFLICT`` if the message made the candidate revert, else ``None``.
        """
        prev = self.received.get(msg.sender)
        if prev is None or msg.seq > prev[0]:
            self.received[msg.sender] = (msg.seq, msg.payload)
        if self.status == PlanStatus.DELAY_CHECK and self._conflicts_with(msg.payload):
            return self._revert(t, bus)
        return None

    def advance(self, t: float, bus: MessageBus) -> PlanStatus | None:
        """Run the timers at time ``t``; returns the final status if the cycle ended now."""
        if self.status == PlanStatus.COMPUTING and t >= self._t_avail - EVENT_TOL:
            if t > self._t_a + EVENT_TOL:
                return self._finish(PlanStatus.LATE, t)
            self._candidate = self.committed.then(self._new, self._t_a, self._t_decision)
            if not self.enabled:
                return self._commit(t, bus)
            # The candidate equals the committed plan before A: only the new part needs checks.
            self._candidate_boxes = None  # built on first need
            self._checked = {}
            if self._conflicts_with(*(m for _, m in self.received.values())):
                return self._finish(PlanStatus.CONFLICT, t)
            self.status = PlanStatus.DELAY_CHECK
            self._t_commit = t + self.delta_max
            self._broadcast(t, bus, self._candidate)
        if self.status == PlanStatus.DELAY_CHECK and t >= self._t_commit - EVENT_TOL:
            if t > self._t_a + EVENT_TOL:
                return self._revert(t, bus, PlanStatus.LATE)
            return self._commit(t, bus)
        return None

    def next_event_time(self) -> float:
        if self.status == PlanStatus.COMPUTING:
            return self._t_avail
        if self.status == PlanStatus.DELAY_CHECK:
            return self._t_commit
        return np.inf

    # -- internals ---------------------------------------------------------------------------
    def _conflicts_with(self, *messages: TrajectoryMessage) -> bool:
        """Whether the candidate conflicts with any plan (committed or candidate) in ``messages``.

        Plans whose bounding box is apart from the candidate's are cleared without building swept
        boxes. A plan already found clear of this candidate is not tested again (a commit
        message carries the very plan that was announced as candidate); the checked plans stay
        referenced so their identities remain unique.
        """
        started = time.perf_counter()
        try:
            return self._test(messages)
        finally:
            self.check_seconds += time.perf_counter() - started

    def _test(self, messages: tuple[TrajectoryMessage, ...]) -> bool:
        checked, margin = self._checked, self._margin_tuple
        bounds = trajectory_bounds(self._new)
        others = []
        for msg in messages:
            for plan in (msg.committed, msg.candidate):
                if plan is None or id(plan) in checked:
                    continue
                checked[id(plan)] = plan
                if bounds_meet(bounds, plan_bounds(plan), margin):
                    others.append(plan_boxes(plan))
        if not others:
            return False
        if self._candidate_boxes is None:
            self._candidate_boxes = trajectory_boxes(self._new)
        boxes = others[0] if len(others) == 1 else SweptBoxes.concat(others)
        return conflict(self._candidate_boxes, boxes, self.margin)

    def _revert(self, t: float, bus: MessageBus, status: PlanStatus = PlanStatus.CONFLICT) -> PlanStatus:
        """Drop the published candidate and tell the others, so they stop avoiding it."""
        self._finish(status, t)
        self._broadcast(t, bus, None)
        return status

    def _commit(self, t: float, bus: MessageBus) -> PlanStatus:
        self.committed = self._candidate
        self._finish(PlanStatus.COMMITTED, t)
        self._broadcast(t, bus, None)
        return PlanStatus.COMMITTED

    def _finish(self, status: PlanStatus, t: float) -> PlanStatus:
        self.status = status
        self.t_status = t
        self._new = self._candidate = self._candidate_boxes = None
        self._checked: dict[int, Plan] = {}
        self._t_avail = self._t_a = self._t_commit = np.inf
        return status

    def _broadcast(self, t: float, bus: MessageBus, candidate: Plan | None) -> None:
        self._seq += 1
        msg = TrajectoryMessage(self.committed, candidate, self._t_a if candidate else t)
        bus.broadcast(t, self.index, "trajectory", self._seq, msg)
