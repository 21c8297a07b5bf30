"""A variable-size set view of the swarm's observations: only the known obstacles and teammates."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv
from pettingzoo.utils.wrappers import BaseParallelWrapper

from primer_env.observation import OBS_KEYS, SLOT_DIM

#: The entity groups that become sequences, with the mask that says which slots are filled.
SET_KEYS = (("obstacles", "obstacles_mask"), ("agents", "agents_mask"))


class SequenceObservation(BaseParallelWrapper):
    """Each drone's observation as ``own`` plus the *sets* of known obstacles and teammates.

    ## Observation Space

    ``Dict(own=Box(-1, 1, (11,)), obstacles=Sequence(Box(-1, 1, (33,))),
    agents=Sequence(Box(-1, 1, (33,))))`` per drone. ``obstacles`` holds only the filled slots
    of the padded observation (where ``obstacles_mask`` is 1), nearest first, one ``(33,)``
    ``float32`` array per entity; ``agents`` likewise. The masks are dropped: a sequence's length
    is the mask's sum, at most ``max_obstacles`` / ``max_agents``. With ``stack=False`` (the
    default, Gymnasium's ``Sequence`` default) a sequence is a tuple of arrays; with
    ``stack=True`` one ``(length, 33)`` array (``(0, 33)`` when empty).

    Gymnasium cannot flatten ``Sequence`` spaces and TorchRL / SuperSuit / RLlib's default
    models do not take them: this view is for set encoders (deep sets, attention) written by
    hand. Use :class:`~primer_env.wrappers.flatten.FlattenObservation` or the raw ``Dict`` (with
    masks) for those libraries.

    ## Everything else

    Actions, rewards, terminations, truncations and infos pass through unchanged; so does
    ``unwrapped``. All drones share one space object.

    Args:
        env: a ``ParallelEnv`` whose drones share one ``Dict`` observation space with the
            :data:`~primer_env.observation.OBS_KEYS` entries (a ``UAVSwarmEnv``).
        stack: give each sequence as one stacked array instead of a tuple of arrays.

    Raises:
        ValueError: if ``env`` is not such an environment.
    """

    def __init__(self, env: ParallelEnv, stack: bool = False) -> None:
        if not isinstance(env, ParallelEnv):
            raise ValueError(f"env must be a pettingzoo ParallelEnv, got {type(env).__name__}")
        super().__init__(env)
        dict_space = env.observation_space(env.possible_agents[0])
        if not isinstance(dict_space, spaces.Dict) or set(dict_space.keys()) != set(OBS_KEYS):
            raise ValueError(f"the observation space must be a Dict with keys {OBS_KEYS}, got {dict_space}")
        self.stack = bool(stack)
        self.max_lengths: dict[str, int] = {}
        entries: dict[str, spaces.Space] = {"own": dict_space["own"]}
        for key, mask_key in SET_KEYS:
            slot_space = dict_space[key]
            if not isinstance(slot_space, spaces.Box) or slot_space.shape[1:] != (SLOT_DIM,):
                raise ValueError(
                    f"observation entry {key!r} must be a Box (slots, {SLOT_DIM}), got {slot_space}"
                )
            if dict_space[mask_key].shape != slot_space.shape[:1]:
                raise ValueError(f"{mask_key!r} must have shape {slot_space.shape[:1]}")
            self.max_lengths[key] = slot_space.shape[0]
            # Every slot shares the bounds, so one row of the padded Box is the feature space.
            feature = spaces.Box(slot_space.low[0], slot_space.high[0], dtype=np.float32)
            entries[key] = spaces.Sequence(feature, stack=self.stack)
        self._space = spaces.Dict(entries)

    def observation_space(self, agent: str) -> spaces.Dict:
        if agent not in self.env.possible_agents:
            raise ValueError(f"agent must be one of {self.env.possible_agents}, got {agent!r}")
        return self._space

    def to_sequences(self, obs: dict[str, Any]) -> dict[str, Any]:
        """One drone's padded ``Dict`` observation as the set view of :meth:`observation_space`."""
        if not isinstance(obs, dict):
            raise ValueError(f"obs must be a dict with keys {OBS_KEYS}, got {type(obs).__name__}")
        missing = [k for k in OBS_KEYS if k not in obs]
        if missing:
            raise ValueError(f"obs lacks key(s) {missing}; expected {OBS_KEYS}")
        out: dict[str, Any] = {"own": np.asarray(obs["own"], dtype=np.float32)}
        for key, mask_key in SET_KEYS:
            slots = np.asarray(obs[key], dtype=np.float32)
            mask = np.asarray(obs[mask_key])
            if slots.shape != (self.max_lengths[key], SLOT_DIM) or mask.shape != slots.shape[:1]:
                raise ValueError(
                    f"obs[{key!r}] / obs[{mask_key!r}] must have shapes ({self.max_lengths[key]}, {SLOT_DIM})"
                    f" / ({self.max_lengths[key]},), got {slots.shape} / {mask.shape}"
                )
            # Boolean indexing keeps the slot order, which the encoding already made nearest first.
            filled = slots[mask > 0.5]
            out[key] = filled if self.stack else tuple(filled)
        return out

    def reset(
        self, seed: int | None = None, options: dict | None = None
    ) -> tuple[dict[str, dict[str, Any]], dict[str, dict[str, float]]]:
        obs, infos = self.env.reset(seed=seed, options=options)
        return {a: self.to_sequences(o) for a, o in obs.items()}, infos

    def step(self, actions: dict[str, Any]) -> tuple[dict[str, dict[str, Any]], dict, dict, dict, dict]:
        obs, rewards, terms, truncs, infos = self.env.step(actions)
        return {a: self.to_sequences(o) for a, o in obs.items()}, rewards, terms, truncs, infos
