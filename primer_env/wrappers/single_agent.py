"""A single-agent Gymnasium view of the swarm environment (registered as ``primer/UAVSingle-v0``)."""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np

from primer_env.env import UAVSwarmEnv, as_seed


class UAVSingleEnv(gymnasium.Env):
    """One drone among dynamic obstacles, as a plain ``gymnasium.Env``.

    The observation and action spaces are those of ``drone_0`` in
    :class:`~primer_env.env.UAVSwarmEnv` (a ``Dict`` observation, a ``Box(22)`` trajectory
    action). ``step`` forwards the action (ignored while the drone is not decision-due, see
    ``info["decision_due"]``); reward, termination and truncation are the drone's. The episode
    metrics are in ``info["metrics"]`` at the end of an episode (a dict of floats).

    Args:
        render_mode: ``"rgb_array"``, ``"human"`` or ``None``.
        **kwargs: :class:`~primer_env.config.EnvConfig` fields; the default scenario is
            ``single_trefoil``. ``num_drones`` must be 1 (other scenarios accept it).
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 10}

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        kwargs.setdefault("scenario", "single_trefoil")
        if kwargs.get("num_drones", 1) != 1:
            raise ValueError(f"num_drones must be 1 for the single-agent view, got {kwargs['num_drones']}")
        if kwargs["scenario"] != "single_trefoil":
            kwargs["num_drones"] = 1
        self.env = UAVSwarmEnv(render_mode=render_mode, **kwargs)
        self.render_mode = render_mode
        self.agent = self.env.possible_agents[0]
        self.observation_space = self.env.observation_space(self.agent)
        self.action_space = self.env.action_space(self.agent)
        self.metadata = {**self.metadata, "render_fps": self.env.metadata["render_fps"]}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        seed = None if seed is None else as_seed(seed)
        super().reset(seed=seed)
        obs, infos = self.env.reset(seed=seed, options=options)
        return obs[self.agent], infos[self.agent]

    def step(self, action: np.ndarray):
        obs, rew, term, trunc, infos = self.env.step({self.agent: action})
        info = dict(infos[self.agent])
        if term[self.agent] or trunc[self.agent]:
            info["metrics"] = self.env.metrics()
        return obs[self.agent], rew[self.agent], term[self.agent], trunc[self.agent], info

    def set_compute_time(self, seconds: float) -> None:
        """Report the planner's wall-clock time for the next action (latency_mode="measured")."""
        self.env.set_compute_time(self.agent, seconds)

    def render(self):
        return self.env.render()

    def close(self) -> None:
        self.env.close()
