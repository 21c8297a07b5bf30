"""A flat-vector view of the swarm's observations, for consumers that want one ``Box`` per drone."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray
from pettingzoo import ParallelEnv
from pettingzoo.utils.wrappers import BaseParallelWrapper

from primer_env.observation import OBS_KEYS

FloatArray = NDArray[np.float32]


class FlattenObservation(BaseParallelWrapper):
    """Each drone's ``Dict`` observation as one flat ``float32`` vector.

    ## Observation Space

    ``Box(low, high, (n,), float32)`` per drone, the concatenation of the ``Dict`` entries in
    the fixed order :data:`primer_env.observation.OBS_KEYS` (``own``, ``obstacles``,
    ``obstacles_mask``, ``agents``, ``agents_mask``), each raveled row-major; the bounds are the
    entries' bounds. With the defaults (4 obstacle slots, 4 agent slots) ``n = 11 + 4*33 + 4 +
    4*33 + 4 = 283``. :attr:`slices` says where each key lives; :meth:`unflatten` inverts it.
    (``gymnasium.spaces.flatten`` would use the ``Dict``'s sorted key order instead.)

    ## Everything else

    Actions, rewards, terminations, truncations and infos pass through unchanged; so does
    ``unwrapped`` (the raw :class:`~primer_env.env.UAVSwarmEnv`). All drones share one space
    object, as PettingZoo's API test and SuperSuit's vector env require.

    Args:
        env: a ``ParallelEnv`` whose drones share one ``Dict`` observation space with the
            :data:`~primer_env.observation.OBS_KEYS` ``Box`` entries (a ``UAVSwarmEnv``).

    Raises:
        ValueError: if ``env`` is not such an environment.
    """

    def __init__(self, env: ParallelEnv) -> None:
        if not isinstance(env, ParallelEnv):
            raise ValueError(f"env must be a pettingzoo ParallelEnv, got {type(env).__name__}")
        super().__init__(env)
        dict_space = env.observation_space(env.possible_agents[0])
        _check_dict_space(dict_space)
        for agent in env.possible_agents[1:]:
            if env.observation_space(agent) != dict_space:
                raise ValueError(f"{agent}'s observation space differs from {env.possible_agents[0]}'s")
        self.dict_space: spaces.Dict = dict_space
        self.shapes: dict[str, tuple[int, ...]] = {k: dict_space[k].shape for k in OBS_KEYS}
        self.slices: dict[str, slice] = {}
        start = 0
        for key in OBS_KEYS:
            size = int(np.prod(self.shapes[key]))
            self.slices[key] = slice(start, start + size)
            start += size
        low = np.concatenate([np.ravel(dict_space[k].low) for k in OBS_KEYS]).astype(np.float32)
        high = np.concatenate([np.ravel(dict_space[k].high) for k in OBS_KEYS]).astype(np.float32)
        self._space = spaces.Box(low, high, dtype=np.float32)

    def observation_space(self, agent: str) -> spaces.Box:
        if agent not in self.env.possible_agents:
            raise ValueError(f"agent must be one of {self.env.possible_agents}, got {agent!r}")
        return self._space

    def flatten(self, obs: dict[str, Any]) -> FloatArray:
        """One drone's ``Dict`` observation as the flat vector of :meth:`observation_space`."""
        if not isinstance(obs, dict):
            raise ValueError(f"obs must be a dict with keys {OBS_KEYS}, got {type(obs).__name__}")
        missing = [k for k in OBS_KEYS if k not in obs]
        if missing:
            raise ValueError(f"obs lacks key(s) {missing}; expected {OBS_KEYS}")
        parts = []
        for key in OBS_KEYS:
            value = np.asarray(obs[key], dtype=np.float32)
            if value.shape != self.shapes[key]:
                raise ValueError(f"obs[{key!r}] must have shape {self.shapes[key]}, got {value.shape}")
            parts.append(value.ravel())
        return np.concatenate(parts)

    def unflatten(self, flat: Any) -> dict[str, FloatArray]:
        """The ``Dict`` observation of a flat vector; a batch ``(..., n)`` gives ``(..., *shape)`` entries."""
        arr = np.asarray(flat, dtype=np.float32)
        if arr.ndim == 0 or arr.shape[-1] != self._space.shape[0]:
            raise ValueError(f"flat must have shape (..., {self._space.shape[0]}), got {arr.shape}")
        batch = arr.shape[:-1]
        return {k: arr[..., self.slices[k]].reshape(*batch, *self.shapes[k]) for k in OBS_KEYS}

    def reset(
        self, seed: int | None = None, options: dict | None = None
    ) -> tuple[dict[str, FloatArray], dict[str, dict[str, float]]]:
        obs, infos = self.env.reset(seed=seed, options=options)
        return {a: self.flatten(o) for a, o in obs.items()}, infos

    def step(self, actions: dict[str, Any]) -> tuple[dict[str, FloatArray], dict, dict, dict, dict]:
        obs, rewards, terms, truncs, infos = self.env.step(actions)
        return {a: self.flatten(o) for a, o in obs.items()}, rewards, terms, truncs, infos


def _check_dict_space(space: spaces.Space) -> None:
    if not isinstance(space, spaces.Dict):
        raise ValueError(f"the observation space must be a gymnasium Dict, got {space}")
    if set(space.keys()) != set(OBS_KEYS):
        raise ValueError(f"the observation Dict must have keys {OBS_KEYS}, got {tuple(space.keys())}")
    for key in OBS_KEYS:
        if not isinstance(space[key], spaces.Box):
            raise ValueError(f"observation entry {key!r} must be a Box, got {space[key]}")
