"""A background thread for the expert's CasADi work, so that a call stops waiting at its deadline.

IPOPT's own budget (``max_cpu_time``) bounds one solve, not a label: a label may build a new
problem shape (seconds) and solve several guesses. :class:`Worker` runs each build and solve on
one daemon thread and lets the caller wait for it until a deadline; work that is still running
then is left to finish in the background (a build is kept for the next call; a late solve's
result is dropped), and the caller returns ``timeout`` in time. CasADi releases the GIL while it
builds and solves, so the waiting thread keeps its clock.

One thread only: CasADi functions are not reentrant, and the work of one call runs in order.
The thread is a daemon, so an interpreter that exits does not wait for a long build.
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future
from typing import Any, TypeVar

T = TypeVar("T")


class DeadlineExceeded(Exception):
    """The work was not done by the deadline (it may still finish in the background)."""


def wait_for(future: Future[T], deadline: float) -> T:
    """The future's result, or :class:`DeadlineExceeded` once ``time.perf_counter()`` passes
    ``deadline``; the future's exception is raised here."""
    try:
        return future.result(timeout=max(0.0, deadline - time.perf_counter()))
    except TimeoutError:
        raise DeadlineExceeded from None


class Worker:
    """One daemon thread that runs submitted functions in order."""

    def __init__(self) -> None:
        self._jobs: queue.SimpleQueue[tuple[Callable[[], Any], Future]] = queue.SimpleQueue()
        self._thread: threading.Thread | None = None

    def submit(self, fn: Callable[[], T]) -> Future[T]:
        future: Future[T] = Future()
        self._jobs.put((fn, future))
        if self._thread is None or not self._thread.is_alive():
            self._thread = threading.Thread(target=self._loop, name="expert-casadi", daemon=True)
            self._thread.start()
        return future

    def run(self, fn: Callable[[], T], deadline: float) -> T:
        """``fn()``'s result, or :class:`DeadlineExceeded` once ``time.perf_counter()`` passes
        ``deadline``; an exception of ``fn`` is raised here."""
        return wait_for(self.submit(fn), deadline)

    def _loop(self) -> None:
        while True:
            fn, future = self._jobs.get()
            if not future.set_running_or_notify_cancel():
                continue
            try:
                future.set_result(fn())
            except BaseException as exc:  # handed to the waiting caller, not lost in this thread
                future.set_exception(exc)
