"""A broadcast message bus with random delivery delays in ``[0, delta_max]``.

Each receiver gets its own independently drawn delay, so messages from one sender can reach two
drones at different times and messages can overtake each other; receivers order what they keep by
the sender's sequence numbers.
"""

from __future__ import annotations

import heapq
import itertools
from typing import Any, NamedTuple

import numpy as np


class Message(NamedTuple):
    """A delivered broadcast: who sent it, when, its per-sender sequence number and payload."""

    sender: int
    kind: str
    seq: int
    sent: float
    payload: Any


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
        self._heap: list[tuple[float, int, int, Message]] = []
        self._counter = itertools.count()
        self._delays: list[float] = []
        self._next = 0

    def broadcast(self, t: float, sender: int, kind: str, seq: int, payload: Any) -> None:
        """Send ``payload`` at time ``t`` to every node but the sender."""
        msg = Message(sender, kind, seq, t, payload)
        heap, counter = self._heap, self._counter
        for r in range(self.num_nodes):
            if r != sender:
                heapq.heappush(heap, (t + self._delay(), next(counter), r, msg))

    def _delay(self) -> float:
        # Delays are drawn in blocks (one generator call per 256 messages, same stream).
        if self._next >= len(self._delays):
            self._delays = (
                self.rng.uniform(0.0, self.delta_max, 256).tolist() if self.delta_max else [0.0] * 256
            )
            self._next = 0
        self._next += 1
        return self._delays[self._next - 1]

    def pop_due(self, t: float) -> list[tuple[int, Message]]:
        """Every ``(receiver, message)`` whose arrival time is ``<= t``, in arrival order."""
        out = []
        heap = self._heap
        while heap and heap[0][0] <= t:
            _, _, receiver, msg = heapq.heappop(heap)
            out.append((receiver, msg))
        return out

    def next_arrival(self) -> float:
        return self._heap[0][0] if self._heap else np.inf

    def __len__(self) -> int:
        return len(self._heap)
