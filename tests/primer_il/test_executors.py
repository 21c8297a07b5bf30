import functools
import os

import numpy as np
import pytest

import primer_env
from experts.config import ExpertConfig
from experts.expert import Expert
from primer_il.executors import ExecutorConfig, ProcessExecutor, SerialExecutor, make_executor

CFG = ExpertConfig(variant="parm", num_trajs=1, extra_guesses=1)


def _observations(n=4):
    env = primer_env.parallel_env(scenario="random", num_drones=2, num_obstacles=1)
    out = []
    for seed in range(n // 2):
        obs, _ = env.reset(seed=seed)
        out += list(obs.values())
    return out


class _CrashingExpert:
    """Kills its worker process on observations whose velocity x is marked (a segfault stand-in)."""

    def __init__(self) -> None:
        self.expert = Expert(CFG)

    def solve(self, obs):
        if obs["own"][0] == 0.5:
            os._exit(13)
        return self.expert.solve(obs)


def _same(a, b):
    assert [x.status for x in a] == [y.status for y in b]
    for x, y in zip(a, b, strict=True):
        np.testing.assert_allclose(x.actions, y.actions, atol=1e-9)


def test_process_labels_equal_serial():
    obs = _observations(4)
    serial = SerialExecutor(functools.partial(Expert, CFG)).map(obs)
    pool = ProcessExecutor(functools.partial(Expert, CFG), workers=2)
    try:
        _same(pool.map(obs), serial)
    finally:
        pool.close()
    assert all(label.ok for label in serial)


def test_a_dying_worker_loses_no_item():
    obs = _observations(4)
    bad = dict(obs[1], own=obs[1]["own"].copy())
    bad["own"][0] = 0.5
    pool = ProcessExecutor(_CrashingExpert, workers=2)
    try:
        labels = pool.map([obs[0], bad, obs[2], obs[3]])
        assert len(labels) == 4
        assert labels[1].status == "error" and "worker failed twice" in labels[1].message
        assert all(labels[i].ok for i in (0, 2, 3))  # the others were retried on a fresh pool
        assert pool.map(obs[:1])[0].ok  # and the pool still works afterwards
    finally:
        pool.close()


def test_bad_executor_config():
    with pytest.raises(ValueError, match=r"executor\.backend"):
        ExecutorConfig(backend="threads")
    with pytest.raises(ValueError, match=r"executor\.workers"):
        ExecutorConfig(workers=0)


@pytest.mark.slow
def test_ray_actor_pool_on_a_local_cluster():
    ray = pytest.importorskip("ray")
    obs = _observations(2)
    executor = make_executor(ExecutorConfig(backend="ray", workers=2), functools.partial(Expert, CFG))
    try:
        _same(executor.map(obs), SerialExecutor(functools.partial(Expert, CFG)).map(obs))
    finally:
        executor.close()
        ray.shutdown()
