"""Tests of ``primer_env.core.comm``: the delayed broadcast bus.

Arrival times are measured from outside: the bus is polled on a fine time grid, so a message first
returned at grid time ``t_k`` arrived in ``(t_{k-1}, t_k]``.
"""

import numpy as np
import pytest

from primer_env.core.comm import Message, MessageBus

STEP = 1e-4


def _poll(bus, t_start, t_stop):
    """Poll on a fine grid; return ``[(grid_time, receiver, message), ...]`` in the order seen."""
    seen = []
    for t in np.arange(t_start, t_stop + STEP, STEP):
        seen.extend((float(t), r, m) for r, m in bus.pop_due(float(t)))
    return seen


def test_broadcast_reaches_everyone_but_the_sender_within_delta_max():
    bus = MessageBus(4, 0.05, np.random.default_rng(0))
    bus.broadcast(1.0, sender=2, kind="traj", seq=7, payload={"x": 1})
    assert len(bus) == 3
    got = _poll(bus, 1.0, 1.06)
    assert sorted(r for _, r, _ in got) == [0, 1, 3]
    for t, _, msg in got:
        assert msg == Message(sender=2, kind="traj", seq=7, sent=1.0, payload={"x": 1})
        assert 1.0 <= t <= 1.0 + 0.05 + STEP
    assert len(bus) == 0


def test_delays_cover_zero_to_delta_max():
    delta_max = 0.05
    bus = MessageBus(2, delta_max, np.random.default_rng(1))
    for k in range(300):
        bus.broadcast(0.0, sender=k % 2, kind="x", seq=k, payload=None)
    got = _poll(bus, 0.0, 0.06)
    assert len(got) == 300
    delays = np.array([t for t, _, _ in got])
    assert delays.min() >= 0.0 and delays.max() <= delta_max + STEP
    assert delays.min() < 0.005 and delays.max() > 0.045  # uniform over the whole interval
    assert abs(delays.mean() - delta_max / 2) < 0.005
    assert all(r != m.sender for _, r, m in got)


def test_pop_due_returns_only_due_messages_in_arrival_order():
    def fill(seed):
        bus = MessageBus(5, 0.2, np.random.default_rng(seed))
        for k in range(20):
            bus.broadcast(0.01 * k, sender=k % 5, kind="x", seq=k, payload=k)
        return bus

    # Arrival time of every (receiver, sender, seq), measured on a twin bus with the same draws.
    arrival = {(r, m.sender, m.seq): t for t, r, m in _poll(fill(3), 0.0, 0.5)}
    assert len(arrival) == 20 * 4

    bus = fill(3)
    t_mid = 0.12
    due = bus.pop_due(t_mid)
    assert due, "some messages must be due by then"
    due_times = [arrival[(r, m.sender, m.seq)] for r, m in due]
    assert all(t <= t_mid + STEP for t in due_times)
    assert due_times == sorted(due_times)
    expected_due = {k for k, t in arrival.items() if t <= t_mid - STEP}
    assert expected_due <= {(r, m.sender, m.seq) for r, m in due}
    assert bus.next_arrival() > t_mid

    rest = bus.pop_due(np.inf)
    rest_times = [arrival[(r, m.sender, m.seq)] for r, m in rest]
    assert rest_times == sorted(rest_times)
    assert len(due) + len(rest) == 80
    assert bus.pop_due(np.inf) == [] and bus.next_arrival() == np.inf


def test_zero_delay_delivers_at_send_time():
    bus = MessageBus(3, 0.0, np.random.default_rng(0))
    bus.broadcast(2.5, sender=0, kind="share", seq=1, payload="p")
    assert bus.pop_due(2.5 - 1e-9) == []
    got = bus.pop_due(2.5)
    assert sorted(r for r, _ in got) == [1, 2]
    assert bus.next_arrival() == np.inf


def test_single_node_bus_delivers_nothing():
    bus = MessageBus(1, 0.05, np.random.default_rng(0))
    bus.broadcast(0.0, sender=0, kind="x", seq=0, payload=None)
    assert len(bus) == 0 and bus.pop_due(1.0) == []


@pytest.mark.parametrize(
    ("num_nodes", "delta_max", "match"),
    [
        (0, 0.05, "num_nodes"),
        (-1, 0.05, "num_nodes"),
        (3, -0.01, "delta_max"),
        (3, np.nan, "delta_max"),
        (3, np.inf, "delta_max"),
    ],
)
def test_bad_arguments_raise(num_nodes, delta_max, match):
    with pytest.raises(ValueError, match=match):
        MessageBus(num_nodes, delta_max, np.random.default_rng(0))
