"""Guesses solved in worker processes: the same labels, stops that free the workers, clear errors."""

from __future__ import annotations

import os
import pickle
import signal
import time

import numpy as np
import pytest

from experts import Expert, ExpertConfig
from experts.bench import make_scenes
from experts.deadline import DeadlineExceeded
from experts.solve_pool import SolvePool


@pytest.fixture(scope="module")
def scenes() -> list[dict]:
    return make_scenes(3, 3)


def _same(a, b) -> bool:
    return (
        a.status == b.status
        and a.statuses == b.statuses
        and np.array_equal(a.actions, b.actions)
        and np.array_equal(a.costs, b.costs)
    )


@pytest.mark.parametrize("variant, trajs", [("parm", 6), ("parm_star", 1)])
def test_two_processes_give_the_labels_of_one(scenes, variant: str, trajs: int) -> None:
    one = Expert(ExpertConfig(variant=variant, num_trajs=trajs))
    two = Expert(ExpertConfig(variant=variant, num_trajs=trajs, solve_processes=2))
    try:
        for obs in scenes:
            a, b = one.solve(obs), two.solve(obs)
            assert a.ok and _same(a, b), (a.message, b.message)
    finally:
        two._pool.close()


def _problem(scenes) -> tuple:
    """A PARM* problem of the first scene, as the expert hands it to its solver."""
    expert = Expert(ExpertConfig(variant="parm_star"))
    caught = []
    original = expert._runner

    def spy():
        runner = original()
        submit = runner.submit
        runner.submit = lambda nlp, x0, p: caught.append((nlp, x0, p)) or submit(nlp, x0, p)
        return runner

    expert._runner = spy
    assert expert.solve(scenes[0]).ok
    return caught[0]


def test_a_stopped_solve_frees_its_worker_and_the_next_result_is_its_own(scenes) -> None:
    nlp, x0, params = _problem(scenes)
    pool = SolvePool(ExpertConfig(variant="parm_star"), 2)
    try:
        first = pool.result(pool.submit(nlp, x0, params), time.perf_counter() + 60)
        for _ in range(3):  # start two, read one, stop the other: the pool is whole again
            tickets = [pool.submit(nlp, x0, params) for _ in range(2)]
            assert pool.result(tickets[0], time.perf_counter() + 60).cost == first.cost
            pool.stop_all()
        assert pool.result(pool.submit(nlp, x0, params), time.perf_counter() + 60).cost == first.cost
        pool.submit(nlp, x0, params)
        pool.stop_all()
        until = time.perf_counter() + 5.0  # a stopped solve ends at IPOPT's next iteration
        while pool.idle() < 2 and time.perf_counter() < until:
            time.sleep(0.001)
        assert pool.idle() == 2
        with pytest.raises(DeadlineExceeded):  # a deadline in the past
            pool.result(pool.submit(nlp, x0, params), time.perf_counter() - 1.0)
    finally:
        pool.close()


def test_a_worker_that_dies_is_replaced_and_one_dying_mid_solve_is_an_error_not_a_hang(scenes) -> None:
    nlp, x0, params = _problem(scenes)
    pool = SolvePool(ExpertConfig(variant="parm_star"), 2)
    try:
        expected = pool.result(pool.submit(nlp, x0, params), time.perf_counter() + 60).cost
        for proc in pool._procs:
            os.kill(proc.proc.pid, signal.SIGKILL)
            proc.proc.wait()
        assert pool.result(pool.submit(nlp, x0, params), time.perf_counter() + 60).cost == expected
        ticket = pool.submit(nlp, x0, params)
        busy = next(p for p in pool._procs if p.ticket == ticket)
        os.kill(busy.proc.pid, signal.SIGKILL)
        with pytest.raises(RuntimeError, match="solve process ended"):
            pool.result(ticket, time.perf_counter() + 60)
        assert pool.result(pool.submit(nlp, x0, params), time.perf_counter() + 60).cost == expected
    finally:
        pool.close()


def test_an_expert_with_workers_pickles_without_them(scenes) -> None:
    expert = Expert(ExpertConfig(variant="parm", solve_processes=2))
    try:
        expert.solve(scenes[0])
        copy = pickle.loads(pickle.dumps(expert))
        assert copy._pool is None and copy.cfg.solve_processes == 2
    finally:
        expert._pool.close()


@pytest.mark.parametrize("bad", [0, -1, 1.5, True, "2"])
def test_bad_process_counts_are_named(bad) -> None:
    with pytest.raises(ValueError, match="solve_processes"):
        ExpertConfig(solve_processes=bad)
