"""Named kill points, so the crash-recovery tests can SIGKILL a training run at a chosen moment.

``PRIMER_KILL_AT=<point>[:<n>]`` makes the ``n``-th pass (default: the first) of this process
through ``kill_point("<point>")`` send itself SIGKILL: no ``finally``, no flush, no atexit, as an
out-of-memory kill or a pulled plug would leave it. ``PRIMER_KILL_ONCE=<path>`` arms the kill only
while ``<path>`` does not exist and creates it just before firing, so that a fault in a worker
process (which the pool restarts) or in a run resumed with the same environment fires once in all.

Without ``PRIMER_KILL_AT`` a kill point costs one environment lookup.
"""

from __future__ import annotations

import os
import signal
from collections import Counter

#: Every kill point and where it sits.
POINTS = {
    "rollout": "collect: after the environments stepped, before the next decision states are labeled",
    "labeling": "collect: a step's labels came back from the executor and are not yet stored",
    "worker_label": "an executor worker (process or Ray actor) while it labels one state",
    "shard_write": "a round's shard is on disk under its temporary name, not yet renamed",
    "manifest_write": "the shard is in place, the manifest does not list it yet",
    "checkpoint_write": "a checkpoint is on disk under its temporary name, not yet renamed",
    "state_write": "the round's checkpoint is in place, state.json does not record the round yet",
}

_passes: Counter[str] = Counter()


def kill_point(name: str) -> None:
    """SIGKILL this process here if ``PRIMER_KILL_AT`` names ``name`` and its pass count is reached."""
    spec = os.environ.get("PRIMER_KILL_AT")
    if not spec:
        return
    if name not in POINTS:
        raise ValueError(f"unknown kill point {name!r}; known: {sorted(POINTS)}")
    point, _, count = spec.partition(":")
    if point not in POINTS:
        raise ValueError(f"PRIMER_KILL_AT names an unknown point {point!r}; known: {sorted(POINTS)}")
    if point != name:
        return
    _passes[name] += 1
    if _passes[name] != (int(count) if count else 1):
        return
    flag = os.environ.get("PRIMER_KILL_ONCE")
    if flag:
        try:  # O_EXCL: of several workers passing at once, only the one that creates the flag fires
            os.close(os.open(flag, os.O_CREAT | os.O_EXCL | os.O_WRONLY))
        except FileExistsError:
            return
    os.kill(os.getpid(), signal.SIGKILL)
