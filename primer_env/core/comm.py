"""A broadcast message bus with random delivery delays in ``[0, delta_max]``.

Each receiver gets its own independently drawn delay, so messages from one sender can reach two
drones at different times and messages can overtake each other; receivers order what they keep by
the sender's sequence numbers. Deliveries come out in arrival order, ties in send order.

The pending deliveries are rows of arrays in send order, one per receiver (arrival and send times,
and the message in integer columns, :data:`COLUMNS`), with the earliest arrival kept, so that
compiled code (the swarm's deconfliction, :mod:`primer_env.core.deconfliction`) can send and
deliver without Python objects; a delivery takes every due row in one pass. :class:`MessageBus`
is the Python face of it; messages of Python objects keep their payload in a table, the entry
naming its row.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numba import njit
from numpy.typing import NDArray

#: Delays are drawn from the generator in blocks of this many (one call per block, same stream).
DELAY_BLOCK = 256
#: The integer columns of an entry.
COLUMNS = ("counter", "receiver", "sender", "kind", "seq", "a", "b")
COUNTER, RECEIVER, SENDER, KIND, SEQ, A, B = range(len(COLUMNS))
#: ``kind`` of a message whose payload is a Python object (row ``a`` of the payload table).
KIND_OBJECT = 0
#: The bus's counters: entries in the heap, entries ever sent, delays used of the current block,
#: and the number of nodes.
SIZE, SENT, USED, NODES = range(4)


class Message(NamedTuple):
    """A delivered broadcast: who sent it, when, its per-sender sequence number and payload."""

    sender: int
    kind: str
    seq: int
    sent: float
    payload: Any


@njit(cache=True)
def _refill(delays: np.ndarray, delta_max: float, rng: np.random.Generator) -> None:
    """The next block of delays (a call of its own: passing the generator to a function costs
    reference counting, which a call per message would pay for every message)."""
    if delta_max > 0.0:
        delays[:] = rng.uniform(0.0, delta_max, len(delays))
    else:
        delays[:] = 0.0


@njit(cache=True)
def send(
    times: np.ndarray,
    ints: np.ndarray,
    state: np.ndarray,
    earliest: np.ndarray,
    delays: np.ndarray,
    delta_max: float,
    rng: np.random.Generator,
    t: float,
    sender: int,
    kind: int,
    seq: int,
    a: int,
    b: int,
) -> None:
    """Broadcast at ``t`` to every node but ``sender`` (the arrays need room for them)."""
    # The counters live in locals during the loop (writes through ``state`` would be reloaded
    # at every use).
    size, sent, used, first = state[SIZE], state[SENT], state[USED], earliest[0]
    for r in range(state[NODES]):
        if r == sender:
            continue
        if used == len(delays):
            _refill(delays, delta_max, rng)
            used = 0
        arrival = t + delays[used]
        used += 1
        times[size, 0], times[size, 1] = arrival, t
        ints[size, COUNTER], ints[size, RECEIVER], ints[size, SENDER] = sent, r, sender
        ints[size, KIND], ints[size, SEQ], ints[size, A], ints[size, B] = kind, seq, a, b
        first = min(first, arrival)
        sent += 1
        size += 1
    state[SIZE], state[SENT], state[USED], earliest[0] = size, sent, used, first


@njit(cache=True)
def pop_due(
    times: np.ndarray, ints: np.ndarray, state: np.ndarray, earliest: np.ndarray, t: float,
    out_t: np.ndarray, out: np.ndarray,
) -> int:  # fmt: skip
    """Take every entry due by ``t`` off the bus into ``out_t`` (arrival, sent) and ``out``
    (columns), in arrival order, ties in send order; returns how many."""
    if earliest[0] > t:
        return 0
    # One pass: the due entries out, the rest moved down in order (the pending entries stay in
    # send order, so a stable sort by arrival gives the ties in send order).
    # Rows are copied value by value: a row view costs reference counting, which would dominate
    # a loop this short.
    due, kept, nxt = 0, 0, np.inf
    width = ints.shape[1]
    for i in range(state[SIZE]):
        if times[i, 0] <= t:
            out_t[due, 0], out_t[due, 1] = times[i, 0], times[i, 1]
            for c in range(width):
                out[due, c] = ints[i, c]
            due += 1
        else:
            if kept != i:
                times[kept, 0], times[kept, 1] = times[i, 0], times[i, 1]
                for c in range(width):
                    ints[kept, c] = ints[i, c]
            nxt = min(nxt, times[kept, 0])
            kept += 1
    state[SIZE] = kept
    earliest[0] = nxt
    if due > 1:
        order = np.argsort(out_t[:due, 0], kind="mergesort")
        sorted_t, sorted_ints = out_t[:due][order], out[:due][order]
        out_t[:due], out[:due] = sorted_t, sorted_ints
    return due


@njit(cache=True)
def _send_many(times, ints, state, earliest, delays, delta_max, rng, t, senders, kind, seqs, a) -> None:
    for q in range(len(senders)):
        send(times, ints, state, earliest, delays, delta_max, rng, t, senders[q], kind, seqs[q], a[q], 0)


class MessageBus:
    """Delayed broadcast between ``num_nodes`` nodes.

    Args:
        num_nodes: number of participants (senders and receivers).
        delta_max: upper bound of the delay in seconds (>= 0); delays are uniform in ``[0, delta_max]``.
        rng: the generator that draws the delays.
    """

    def __init__(self, num_nodes: int, delta_max: float, rng: np.random.Generator) -> None:
        if num_nodes < 1:
            raise ValueError(f"num_nodes must be >= 1, got {num_nodes}")
        if not delta_max >= 0 or not np.isfinite(delta_max):
            raise ValueError(f"delta_max must be a finite number >= 0 s, got {delta_max}")
        self.num_nodes = num_nodes
        self.delta_max = float(delta_max)
        self.rng = rng
        self.times = np.zeros((64, 2))  # arrival, sent
        self.ints = np.zeros((64, len(COLUMNS)), dtype=np.int64)
        self.state = np.array([0, 0, DELAY_BLOCK, num_nodes], dtype=np.int64)  # SIZE, SENT, USED, NODES
        self.delays = np.zeros(DELAY_BLOCK)
        self.earliest = np.full(1, np.inf)  # the earliest pending arrival
        self._payloads: list[tuple[str, Any] | None] = []
        self._t = np.zeros(2)
        self._row = np.zeros(len(COLUMNS), dtype=np.int64)

    def reserve(self, broadcasts: int) -> None:
        """Make room for ``broadcasts`` more broadcasts before the next delivery."""
        need = int(self.state[SIZE]) + broadcasts * (self.num_nodes - 1)
        if need > len(self.times):
            size = max(need, 2 * len(self.times))
            self.times = np.concatenate([self.times, np.zeros((size - len(self.times), 2))])
            self.ints = np.concatenate([self.ints, np.zeros((size - len(self.ints), len(COLUMNS)), np.int64)])

    def send(self, t: float, sender: int, kind: int, seq: int, a: int, b: int) -> None:
        """Broadcast a message of integers (``kind`` > 0 for the caller's own kinds)."""
        self.reserve(1)
        send(
            self.times,
            self.ints,
            self.state,
            self.earliest,
            self.delays,
            self.delta_max,
            self.rng,
            t,
            sender,
            kind,
            seq,
            a,
            b,
        )

    def send_many(
        self, t: float, senders: NDArray[np.int64], kind: int, seqs: NDArray[np.int64], a: NDArray[np.int64]
    ) -> None:
        """:meth:`send` of one message per sender, in order (``b`` = 0)."""
        self.reserve(len(senders))
        args = (self.times, self.ints, self.state, self.earliest, self.delays, self.delta_max, self.rng)
        _send_many(*args, t, senders, kind, seqs, a)

    def broadcast(self, t: float, sender: int, kind: str, seq: int, payload: Any) -> None:
        """Send ``payload`` at time ``t`` to every node but the sender."""
        self._payloads.append((kind, payload))
        self.send(t, sender, KIND_OBJECT, seq, len(self._payloads) - 1, 0)

    def message(self, t_sent: float, row: np.ndarray) -> Message:
        """The :class:`Message` of a delivered entry."""
        kind, payload = self._payloads[row[A]] if row[KIND] == KIND_OBJECT else ("int", (row[A], row[B]))
        return Message(int(row[SENDER]), kind, int(row[SEQ]), float(t_sent), payload)

    def pop_due(self, t: float) -> list[tuple[int, Message]]:
        """Every ``(receiver, message)`` whose arrival time is ``<= t``, in arrival order."""
        out_t, out = np.zeros((len(self), 2)), np.zeros((len(self), len(COLUMNS)), dtype=np.int64)
        due = pop_due(
            self.times, self.ints, self.state, self.earliest, min(t, np.finfo(float).max), out_t, out
        )
        return [
            (int(row[RECEIVER]), self.message(sent, row))
            for sent, row in zip(out_t[:due, 1], out[:due], strict=True)
        ]

    def next_arrival(self) -> float:
        return float(self.earliest[0])

    def __len__(self) -> int:
        return int(self.state[SIZE])
