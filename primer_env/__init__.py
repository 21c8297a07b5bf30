"""primer_env: a PettingZoo simulator of asynchronous, perception-aware UAV swarms.

``parallel_env(**kw)`` builds the :class:`~primer_env.env.UAVSwarmEnv` (a ``ParallelEnv``),
``env(**kw)`` its AEC form, and ``raw_env`` is the unwrapped class. Importing the package registers
``primer/UAVSwarm-v0`` with PettingZoo's registry and ``primer/UAVSingle-v0`` (one drone, a
Gymnasium ``Env``) with Gymnasium's.
"""

from __future__ import annotations

from typing import Any

from primer_env.config import EnvConfig
from primer_env.core import kernel_cache
from primer_env.env import UAVSwarmEnv

kernel_cache.refresh()  # before any kernel runs: drop cached kernels compiled from other sources

raw_env = UAVSwarmEnv

__all__ = ["EnvConfig", "UAVSwarmEnv", "env", "parallel_env", "raw_env"]


def parallel_env(**kwargs: Any) -> UAVSwarmEnv:
    """The parallel environment (see :class:`~primer_env.env.UAVSwarmEnv` for the arguments)."""
    return UAVSwarmEnv(**kwargs)


def env(**kwargs: Any):
    """The AEC form (``pettingzoo.utils.parallel_to_aec``), order-enforced."""
    from pettingzoo.utils.conversions import parallel_to_aec

    return parallel_to_aec(UAVSwarmEnv(**kwargs))


def _register() -> None:
    import gymnasium
    import pettingzoo

    if "primer/UAVSwarm-v0" not in pettingzoo.parallel_registry:
        pettingzoo.register("parallel", "primer/UAVSwarm-v0", entry_point="primer_env:parallel_env")
        pettingzoo.register("aec", "primer/UAVSwarm-v0", entry_point="primer_env:env")
    if "primer/UAVSingle-v0" not in gymnasium.registry:
        gymnasium.register("primer/UAVSingle-v0", entry_point="primer_env.wrappers.single_agent:UAVSingleEnv")


_register()
