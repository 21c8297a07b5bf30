"""Worker processes that solve an expert's initial guesses side by side.

IPOPT with MUMPS runs one solve at a time per process (MUMPS is not reentrant, and IPOPT locks
it), so guesses solve in parallel only in separate processes. :class:`SolvePool` starts
``processes`` fresh interpreters running :func:`main`: nothing is copied from a parent that may
run threads, and the caller's script is not imported again (multiprocessing's spawn would need it
guarded). Each worker builds its own NLP per problem shape on first use and keeps it.

The expert starts guesses in rank order whenever a worker is idle, reads the results in rank
order and stops where one process would have stopped, so a label does not depend on the number
of processes; the guesses started ahead and not needed are interrupted (SIGINT, which IPOPT
heeds at its next iteration) before the call returns.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import weakref
from collections.abc import Callable
from multiprocessing.connection import Connection, wait

import numpy as np

from experts.config import ExpertConfig
from experts.deadline import DeadlineExceeded
from experts.nlp import Solution, TrajectoryNLP

#: What a worker sends back for a solve it was told to stop.
_STOPPED = "stopped"


def _serve(inbox: Connection, outbox: Connection) -> None:
    """A worker's loop: the config, then ``(shape, x0, params)`` jobs in; per job a
    :class:`Solution`, :data:`_STOPPED` or an error message out. SIGINT, the pool's word to stop
    a solve, is heard only while one runs (IPOPT then stops at its next iteration)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    cfg: ExpertConfig = inbox.recv()
    outbox.send("ready")
    nlps: dict[tuple[int, int], TrajectoryNLP] = {}
    while (job := _receive_job(inbox)) is not None:
        shape, x0, params = job
        try:
            if shape not in nlps:  # built whole even if told to stop: the next call needs it
                nlps[shape] = TrajectoryNLP(cfg, *shape)
            signal.signal(signal.SIGINT, signal.default_int_handler)
            reply: Solution | str = nlps[shape].solve(x0, params)
        except KeyboardInterrupt:
            reply = _STOPPED
        except Exception as exc:  # the expert reports it as the guess's error
            reply = f"{type(exc).__name__}: {exc}"
        finally:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        outbox.send(reply)


def _receive_job(inbox: Connection) -> tuple | None:
    try:
        return inbox.recv()
    except EOFError:  # the pool is gone
        return None


class _Process:
    """One worker: jobs go down its stdin, replies come up a pipe of its own, so that nothing a
    library prints can garble them (its stdout and stderr are discarded: CasADi warns of every
    stopped solve, and errors come back as replies)."""

    def __init__(self, cfg: ExpertConfig) -> None:
        self.cfg = cfg
        reply_read, reply_write = os.pipe()
        env = {**os.environ, "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
        env["PYTHONPATH"] = os.pathsep.join(p for p in sys.path if p)  # the modules this process sees
        self.proc = subprocess.Popen(
            [sys.executable, "-c", f"from experts.solve_pool import main; main({reply_write})"],
            stdin=subprocess.PIPE,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            pass_fds=(reply_write,),
            env=env,
            start_new_session=True,  # a Ctrl-C in the terminal is the caller's to handle
        )
        os.close(reply_write)
        assert self.proc.stdin is not None
        self.jobs = Connection(os.dup(self.proc.stdin.fileno()), readable=False)
        self.proc.stdin.close()
        self.conn = Connection(reply_read, writable=False)
        self.jobs.send(cfg)
        self.ticket: int | None = None  # the solve it is running
        self.stopping = False  # told to stop it: its reply is read and dropped
        self.started = False  # has said it is ready (before that a SIGINT would end it)

    def send_job(self, job: tuple) -> None:
        if not self.started:
            if self.receive() != "ready":
                raise RuntimeError("an expert solve process did not start")
            self.started = True
        self.jobs.send(job)

    def receive(self) -> Solution | str:
        try:
            return self.conn.recv()
        except EOFError:
            self.ticket = None  # replaced at the next submit
            raise RuntimeError(f"an expert solve process ended (exit status {self.proc.wait()})") from None

    def interrupt(self) -> None:
        try:
            os.kill(self.proc.pid, signal.SIGINT)
        except ProcessLookupError:  # it ended: its pipe says so when read
            pass

    def close(self) -> None:
        self.jobs.close()
        self.conn.close()


class SolvePool:
    """``processes`` solver processes for one expert configuration.

    ``submit`` starts a solve on an idle process and returns a ticket; ``result`` waits for a
    ticket's solution until a deadline, calling ``refill`` whenever a process frees up meanwhile
    (so the caller can start the next guess); ``stop_all`` interrupts the solves still running
    and drops all results not read. Not thread-safe: one expert call uses it at a time.
    """

    def __init__(self, cfg: ExpertConfig, processes: int) -> None:
        if isinstance(processes, bool) or not isinstance(processes, int) or processes < 2:
            raise ValueError(f"processes must be an integer >= 2, got {processes!r}")
        self._procs = [_Process(cfg) for _ in range(processes)]
        self._next_ticket = 0
        self._done: dict[int, Solution | str] = {}
        self._finalizer = weakref.finalize(self, _shut_down, self._procs)

    def idle(self) -> int:
        """How many processes could take a solve now."""
        self._collect(timeout=0.0)
        return sum(p.ticket is None for p in self._procs)

    def submit(self, nlp: TrajectoryNLP, x0: np.ndarray, params: np.ndarray) -> int:
        """Start solving ``nlp``'s problem (by its shape, in a worker) from ``x0``; waits for a
        process to free up if none is idle."""
        while not (idle := [p for p in self._procs if p.ticket is None]):
            self._collect(timeout=None)
        if idle[0].proc.poll() is not None:  # it died (killed, out of memory): start another
            idle[0].close()
            self._procs[self._procs.index(idle[0])] = idle[0] = _Process(idle[0].cfg)
        ticket = self._next_ticket
        self._next_ticket += 1
        idle[0].send_job(((nlp.num_obstacles, nlp.num_agents), x0, params))
        idle[0].ticket = ticket
        return ticket

    def result(self, ticket: int, deadline: float, refill: Callable[[], None] = lambda: None) -> Solution:
        """The ticket's solution; :class:`DeadlineExceeded` once ``time.perf_counter()`` passes
        ``deadline`` (the solve goes on until :meth:`stop_all`); ``RuntimeError`` for a solve
        that raised in the worker."""
        while ticket not in self._done:
            if not self._collect(timeout=max(0.0, deadline - time.perf_counter())):
                raise DeadlineExceeded
            refill()
        reply = self._done.pop(ticket)
        if isinstance(reply, str):
            raise RuntimeError(reply)
        return reply

    def stop_all(self) -> None:
        """Interrupt every running solve; their results, and those not read, are dropped."""
        self._done.clear()
        for proc in self._procs:
            if proc.ticket is not None and not proc.stopping:
                proc.stopping = True
                proc.interrupt()

    def close(self) -> None:
        self._finalizer()

    def _collect(self, timeout: float | None) -> bool:
        """Read the replies that are there, waiting up to ``timeout`` s (``None``: as long as it
        takes) for one; whether a process freed up."""
        busy = {p.conn: p for p in self._procs if p.ticket is not None}
        freed = False
        for conn in wait(list(busy), timeout):
            proc = busy[conn]
            reply = proc.receive()
            if not proc.stopping:
                self._done[proc.ticket] = reply
            proc.ticket, proc.stopping, freed = None, False, True
        return freed


def _shut_down(procs: list[_Process]) -> None:
    for proc in procs:
        try:
            if proc.ticket is not None:
                proc.interrupt()
            proc.jobs.send(None)
        except (OSError, ValueError):
            pass
    for proc in procs:
        try:
            proc.proc.wait(timeout=2.0)
        except subprocess.TimeoutExpired:
            proc.proc.kill()
            proc.proc.wait()
        proc.close()


def main(reply_fd: int) -> None:
    """A worker process's entry: jobs from stdin, replies to ``reply_fd``."""
    replies = Connection(reply_fd, readable=False)
    _serve(Connection(os.dup(0), writable=False), replies)
