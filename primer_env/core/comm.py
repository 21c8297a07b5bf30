"""A broadcast message bus with random delivery delays in ``[0, delta_max]``.

Each receiver gets its own independently drawn delay, so messages from one sender can reach two
drones at different times and messages can overtake each other; receivers order what they keep by
the sender's sequence numbers. Deliveries come out in arrival order, ties in send order.

The pending deliveries are a binary heap in arrays, one entry per receiver, keyed by (arrival,
send counter), with the message in integer columns (:data:`COLUMNS`), so that compiled code (the
swarm's deconfliction, :mod:`primer_env.core.deconfliction`) can send and deliver without Python
objects. :class:`MessageBus` is the Python face of it; messages of Python objects keep their
payload in a table, the entry naming its row.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numba import njit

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
def _before(times: np.ndarray, ints: np.ndarray, i: int, j: int) -> bool:
    if times[i, 0] != times[j, 0]:
        return times[i, 0] < times[j, 0]
    return ints[i, COUNTER] < ints[j, COUNTER]


@njit(cache=True)
def _swap(times: np.ndarray, ints: np.ndarray, i: int, j: int) -> None:
    for c in range(times.shape[1]):
        times[i, c], times[j, c] = times[j, c], times[i, c]
    for c in range(ints.shape[1]):
        ints[i, c], ints[j, c] = ints[j, c], ints[i, c]


@njit(cache=True)
def _next_delay(state: np.ndarray, delays: np.ndarray, delta_max: float, rng: np.random.Generator) -> float:
    if state[USED] == len(delays):
        if delta_max > 0.0:
            delays[:] = rng.uniform(0.0, delta_max, len(delays))
        else:
            delays[:] = 0.0
        state[USED] = 0
    state[USED] += 1
    return delays[state[USED] - 1]


@njit(cache=True)
def send(
    times: np.ndarray,
    ints: np.ndarray,
    state: np.ndarray,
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
    for r in range(state[NODES]):
        if r == sender:
            continue
        i = state[SIZE]
        times[i, 0] = t + _next_delay(state, delays, delta_max, rng)
        times[i, 1] = t
        ints[i, COUNTER] = state[SENT]
        ints[i, RECEIVER] = r
        ints[i, SENDER] = sender
        ints[i, KIND] = kind
        ints[i, SEQ] = seq
        ints[i, A] = a
        ints[i, B] = b
        state[SENT] += 1
        state[SIZE] += 1
        while i > 0:  # sift up
            parent = (i - 1) // 2
            if not _before(times, ints, i, parent):
                break
            _swap(times, ints, i, parent)
            i = parent


@njit(cache=True)
def next_arrival(times: np.ndarray, state: np.ndarray) -> float:
    return times[0, 0] if state[SIZE] else np.inf


@njit(cache=True)
def pop(times: np.ndarray, ints: np.ndarray, state: np.ndarray, out_t: np.ndarray, out: np.ndarray) -> None:
    """Take the earliest entry off the heap into ``out_t`` (arrival, sent) and ``out`` (columns)."""
    out_t[:] = times[0]
    out[:] = ints[0]
    last = state[SIZE] - 1
    state[SIZE] = last
    if last == 0:
        return
    times[0] = times[last]
    ints[0] = ints[last]
    i = 0
    while True:  # sift down
        left, right, best = 2 * i + 1, 2 * i + 2, i
        if left < last and _before(times, ints, left, best):
            best = left
        if right < last and _before(times, ints, right, best):
            best = right
        if best == i:
            return
        _swap(times, ints, i, best)
        i = best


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

    def broadcast(self, t: float, sender: int, kind: str, seq: int, payload: Any) -> None:
        """Send ``payload`` at time ``t`` to every node but the sender."""
        self._payloads.append((kind, payload))
        self.send(t, sender, KIND_OBJECT, seq, len(self._payloads) - 1, 0)

    def payload(self, row: int) -> Any:
        """The Python payload kept in row ``row`` of the payload table."""
        return self._payloads[row][1]

    def message(self, t_sent: float, row: np.ndarray) -> Message:
        """The :class:`Message` of a delivered entry."""
        kind, payload = self._payloads[row[A]] if row[KIND] == KIND_OBJECT else ("int", (row[A], row[B]))
        return Message(int(row[SENDER]), kind, int(row[SEQ]), float(t_sent), payload)

    def pop_due(self, t: float) -> list[tuple[int, Message]]:
        """Every ``(receiver, message)`` whose arrival time is ``<= t``, in arrival order."""
        out = []
        while self.state[SIZE] and self.times[0, 0] <= t:
            pop(self.times, self.ints, self.state, self._t, self._row)
            out.append((int(self._row[RECEIVER]), self.message(self._t[1], self._row)))
        return out

    def next_arrival(self) -> float:
        return float(self.times[0, 0]) if self.state[SIZE] else np.inf

    def __len__(self) -> int:
        return int(self.state[SIZE])
