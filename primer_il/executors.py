"""Expert labeling through one small ``map``: serial, a process pool, or a Ray actor pool.

Every backend builds its expert once per worker (``make_expert()``, a picklable callable such as
``functools.partial(Expert, config)``) and maps observations to :class:`~experts.expert.Label`
objects in input order. An expert's ``solve`` reports solver trouble as a status; what is left
to handle here is a worker that raises or dies. Such an item is retried once (on a fresh worker
when the old one died) and then recorded as an ``error`` label, so one bad state never loses a
round.

CasADi solvers are not thread-safe, hence processes (``spawn``: the parent holds torch threads),
and Ray actors rather than tasks: an actor keeps its compiled NLPs between calls.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from multiprocessing import get_context
from typing import Any, Protocol

from experts.expert import Label
from primer_il.faults import kill_point

BACKENDS = ("serial", "process", "ray")
ExpertFactory = Callable[[], Any]


@dataclass
class ExecutorConfig:
    """How expert labels are computed.

    Args:
        backend: ``"serial"`` (in this process), ``"process"`` (a local process pool) or
            ``"ray"`` (an actor pool on a Ray cluster; ``pip install primer[ray]``).
        workers: processes or actors (ignored by ``serial``).
        address: Ray cluster address: ``None`` starts a local cluster, ``"auto"`` joins a running one.
    """

    backend: str = "serial"
    workers: int = 2
    address: str | None = None

    def __post_init__(self) -> None:
        if self.backend not in BACKENDS:
            raise ValueError(f"executor.backend must be one of {BACKENDS}, got {self.backend!r}")
        if not isinstance(self.workers, int) or isinstance(self.workers, bool) or self.workers < 1:
            raise ValueError(f"executor.workers must be an integer >= 1, got {self.workers!r}")


class Executor(Protocol):
    def map(self, observations: Sequence[dict]) -> list[Label]: ...

    def close(self) -> None: ...


def _error_label(exc: BaseException | str) -> Label:
    message = exc if isinstance(exc, str) else f"worker failed twice: {type(exc).__name__}: {exc}"
    return Label.failure("error", message, time.perf_counter())


class SerialExecutor:
    """Labels in the calling process (tests, debugging, one-core machines)."""

    def __init__(self, make_expert: ExpertFactory) -> None:
        self.expert = make_expert()

    def map(self, observations: Sequence[dict]) -> list[Label]:
        return [self._one(obs) for obs in observations]

    def _one(self, obs: dict) -> Label:
        try:
            return self.expert.solve(obs)
        except Exception:
            pass
        try:  # the one retry
            return self.expert.solve(obs)
        except Exception as exc:
            return _error_label(exc)

    def close(self) -> None:
        pass


# -- process pool ------------------------------------------------------------------------------
_worker_expert: Any = None


def _init_worker(make_expert: ExpertFactory) -> None:
    global _worker_expert
    # Ctrl-C reaches the whole process group: the parent stops the run and says so; a worker's
    # own KeyboardInterrupt would only add a traceback per worker.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _worker_expert = make_expert()
    threading.Thread(target=_exit_with_parent, args=(os.getppid(),), daemon=True).start()


def _exit_with_parent(parent: int) -> None:
    """A worker whose parent was killed (SIGKILL skips the pool's shutdown) must not live on."""
    while os.getppid() == parent:
        time.sleep(1.0)
    os._exit(0)


def _solve_in_worker(obs: dict) -> Label:
    kill_point("worker_label")
    return _worker_expert.solve(obs)


class ProcessExecutor:
    """A pool of ``workers`` processes, each holding one expert built at start-up."""

    def __init__(self, make_expert: ExpertFactory, workers: int) -> None:
        self.make_expert = make_expert
        self.workers = workers
        self._pool = self._start()

    def _start(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(
            self.workers,
            mp_context=get_context("spawn"),
            initializer=_init_worker,
            initargs=(self.make_expert,),
        )

    def map(self, observations: Sequence[dict]) -> list[Label]:
        results: list[Label | None] = [None] * len(observations)
        futures = [self._pool.submit(_solve_in_worker, obs) for obs in observations]
        failed, broken = [], False
        for i, fut in enumerate(futures):
            try:
                results[i] = fut.result()
            except BrokenProcessPool:
                failed.append(i)
                broken = True
            except Exception:
                failed.append(i)
        if broken:
            self._restart()
        # Which item killed a worker is unknown, so each unfinished one is retried alone: an
        # innocent item then succeeds, and the culprit breaks only its own retry.
        for i in failed:
            results[i] = self._isolated(observations[i])
        return results  # type: ignore[return-value]

    def _isolated(self, obs: dict) -> Label:
        try:
            return self._pool.submit(_solve_in_worker, obs).result()
        except BrokenProcessPool as exc:
            self._restart()
            return _error_label(exc)
        except Exception as exc:
            return _error_label(exc)

    def _restart(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)
        self._pool = self._start()

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)


# -- Ray actor pool ----------------------------------------------------------------------------
class _LabelActor:
    def __init__(self, make_expert: ExpertFactory) -> None:
        self.expert = make_expert()

    def solve(self, obs: dict) -> Label:
        kill_point("worker_label")
        return self.expert.solve(obs)


class RayExecutor:
    """An actor pool on a Ray cluster: local (``address=None``) or an existing one (``"auto"``)."""

    def __init__(self, make_expert: ExpertFactory, workers: int, address: str | None = None) -> None:
        try:
            import ray
        except ImportError:
            raise ImportError(
                "executor.backend=ray needs Ray: pip install 'primer[ray]' (or use executor=process)"
            ) from None
        self.ray = ray
        if not ray.is_initialized():
            kwargs: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False}
            if address is None:
                kwargs["num_cpus"] = workers
            ray.init(address=address, **kwargs)
        self._remote = ray.remote(num_cpus=1)(_LabelActor)
        self.make_expert = make_expert
        self.actors = [self._remote.remote(make_expert) for _ in range(workers)]

    def map(self, observations: Sequence[dict]) -> list[Label]:
        ray = self.ray
        results: list[Label | None] = [None] * len(observations)
        queue = [(i, 0) for i in range(len(observations))]
        free = list(range(len(self.actors)))
        running: dict[Any, tuple[int, int, int]] = {}
        while queue or running:
            while queue and free:
                i, attempt = queue.pop(0)
                slot = free.pop()
                running[self.actors[slot].solve.remote(observations[i])] = (i, attempt, slot)
            done, _ = ray.wait(list(running), num_returns=1)
            ref = done[0]
            i, attempt, slot = running.pop(ref)
            try:
                results[i] = ray.get(ref)
            except Exception as exc:  # the actor raised, or died and is replaced
                if isinstance(exc, ray.exceptions.RayActorError):
                    self.actors[slot] = self._remote.remote(self.make_expert)
                if attempt >= 1:
                    results[i] = _error_label(exc)
                else:
                    queue.append((i, attempt + 1))
            free.append(slot)
        return results  # type: ignore[return-value]

    def close(self) -> None:
        for actor in self.actors:
            self.ray.kill(actor)
        self.actors = []


def make_executor(config: ExecutorConfig, make_expert: ExpertFactory) -> Executor:
    """The executor of ``config.backend``."""
    if config.backend == "serial":
        return SerialExecutor(make_expert)
    if config.backend == "process":
        return ProcessExecutor(make_expert, config.workers)
    return RayExecutor(make_expert, config.workers, config.address)
