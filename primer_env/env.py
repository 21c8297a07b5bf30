"""The PettingZoo face of the simulator: :class:`UAVSwarmEnv`."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import EzPickle, seeding
from pettingzoo import ParallelEnv

from primer_env.config import EnvConfig
from primer_env.core.trajectory import ACTION_DIM, validate_actions
from primer_env.observation import observation_space
from primer_env.scenarios import SCENARIOS, counts
from primer_env.simulation import StepResult, Swarm

INFO_KEYS = (
    "decision_due",
    "plan_status",
    "in_fov",
    "collision",
    "transl_violation",
    "yaw_violation",
    "compute_time",
    "arrived",
    "lookahead",
    "sim_time",
)


class UAVSwarmEnv(ParallelEnv, EzPickle):
    """Asynchronous multi-UAV trajectory planning among dynamic obstacles with a limited-FOV camera.

    ## Description

    ``n`` drones (``drone_0 .. drone_{n-1}``) fly to their goals among box obstacles that move on
    trefoil knots. Each drone carries a camera (76 x 47 deg, 6 m range) along its body x axis and
    tracks the obstacles it sees; teammates share tracks and trajectories over a message bus with
    random delays. A drone's action is a whole trajectory (coupled position and yaw B-splines, see
    :mod:`primer_env.core.trajectory`). Drones plan asynchronously: a drone is *decision-due* when
    its planner is idle; its plan becomes available after the planner's compute latency, goes
    through Robust MADER deconfliction (check, delay check, commit or revert) and, once committed,
    is flown exactly (differential flatness) from the replanning point A on.

    ## Action Space

    ``Box(-1, 1, (22,), float32)`` per drone: free position control points ``q3..q7`` in frame f
    (/25 m), six free yaw control points relative to the current yaw (/(10 pi)) and the total time
    (mapped onto [0.3, 6] s). Actions of drones that are not decision-due are ignored; partial
    action dicts are accepted. Out-of-range, non-finite or mis-shaped actions raise ``ValueError``.

    ## Observation Space

    A ``Dict`` of fixed-shape float32 arrays in [-1, 1] (see :mod:`primer_env.observation`):
    ``own`` (11: velocity, acceleration, yaw rate, clipped goal in frame f, decision-due flag),
    ``obstacles`` (max_obstacles x 33) + ``obstacles_mask``, ``agents`` (max_agents x 33) +
    ``agents_mask``. A due drone's observation describes the world as seen from its replanning
    point A; the others' describe the current state.

    ## Rewards

    Per drone per step: ``reward_progress`` x (decrease of the distance to the goal)
    + ``reward_arrival`` on arrival + ``reward_collision`` while colliding
    + ``reward_violation`` x (fraction of samples over a dynamic limit)
    + ``reward_fov`` x (fraction of samples with an obstacle in view). The imitation-learning
    toolkit does not use them.

    ## Starting State

    Given by the scenario (``position_exchange``, ``single_trefoil``, ``random``): drones hover
    at their starts; obstacle knot phases, scales and centres are randomized at every reset.

    ## Episode End

    *Termination* (all drones at once) when every drone has arrived (within ``goal_tolerance``
    of its goal, its plan ending there too; a plan it still had in flight is dropped,
    ``plan_status`` = ``ABANDONED``) or, with ``terminate_on_collision``, at any collision.
    *Truncation* at ``max_time`` seconds or after ``max_cycles`` steps. Every drone stays in
    ``agents`` until the episode ends (an arrived drone hovers and still counts as an obstacle).

    ## Infos

    Numeric, the same keys at every step (:data:`INFO_KEYS`): ``decision_due`` (0/1),
    ``plan_status`` (a :class:`~primer_env.core.deconfliction.PlanStatus` code), ``in_fov``
    (obstacles in view at the end of the step), ``collision``, ``transl_violation``,
    ``yaw_violation`` (0/1 during the step), ``compute_time`` (s, last reported), ``arrived``,
    ``lookahead`` (s), ``sim_time`` (s). ``env.metrics()`` gives the episode metrics.

    ## Arguments

    ``render_mode`` (``"rgb_array"``, ``"human"`` or ``None``) and every field of
    :class:`~primer_env.config.EnvConfig` as a keyword argument (scenario, counts, timing,
    latency mode, deconfliction, perception, localization error, camera, limits, rewards).
    In ``latency_mode="measured"`` the caller reports each plan's wall-clock compute time with
    :meth:`set_compute_time` before ``step``; a time reported for a due drone that then gets no
    action is a failed attempt: the drone keeps its plan and is not due again before that time
    has passed (``plan_status`` = ``FAILED``), and the time counts in the compute-time metric.

    ## Version History

    * v0: initial release.
    """

    metadata = {
        "name": "primer_uav_swarm_v0",
        "render_modes": ["rgb_array", "human"],
        "render_fps": 10,
        "is_parallelizable": True,
    }

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        EzPickle.__init__(self, render_mode=render_mode, **kwargs)
        self.config = EnvConfig.from_kwargs(**kwargs)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}"
            )
        self.render_mode = render_mode
        cfg = self.config
        num_drones, num_obstacles = counts(cfg)
        self.max_obstacles = _slots("max_obstacles", cfg.max_obstacles, num_obstacles)
        self.max_agents = _slots("max_agents", cfg.max_agents, num_drones - 1)
        self.possible_agents = [f"drone_{i}" for i in range(num_drones)]
        self.agents: list[str] = []
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self._obs_space = observation_space(self.max_obstacles, self.max_agents)
        self._act_space = spaces.Box(-1.0, 1.0, shape=(ACTION_DIM,), dtype=np.float32)
        self.max_cycles = cfg.max_cycles
        self.metadata = {**self.metadata, "render_fps": round(1.0 / cfg.decision_dt)}
        self._np_random: np.random.Generator | None = None
        self._pending_times: dict[str, float] = {}
        self.swarm: Swarm | None = None
        self._renderer: Any = None

    # -- spaces ------------------------------------------------------------------------------
    def observation_space(self, agent: str) -> spaces.Dict:
        self._check_agent(agent, "agent")
        return self._obs_space

    def action_space(self, agent: str) -> spaces.Box:
        self._check_agent(agent, "agent")
        return self._act_space

    # -- API ---------------------------------------------------------------------------------
    def reset(self, seed: int | None = None, options: dict | None = None):
        if seed is not None:
            seed = as_seed(seed)
        if seed is not None or self._np_random is None:
            self._np_random, _ = seeding.np_random(seed)
        scenario = SCENARIOS[self.config.scenario](self.config, self._np_random)
        self.swarm = Swarm(self.config, scenario, self._np_random)
        self.agents = self.possible_agents[:]
        self._pending_times = {}
        self._last = None
        if self.render_mode == "human":
            self.render()
        return self._observations(), self._infos(None)

    def set_compute_time(self, agent: str, seconds: float) -> None:
        """Report the wall-clock compute time of ``agent``'s next action (latency_mode="measured").

        Without an action for ``agent`` in the next ``step``, the time is that of a failed attempt
        (see the class docstring).
        """
        self._check_agent(agent, "agent")
        if not (np.isfinite(seconds) and seconds >= 0):
            raise ValueError(f"compute time must be a finite number >= 0 s, got {seconds}")
        self._pending_times[agent] = float(seconds)

    def step(self, actions: dict[str, Any]):
        if self.swarm is None or not self.agents:
            raise RuntimeError("call reset() before step() (the episode has ended or not started)")
        swarm, cfg = self.swarm, self.config
        if not isinstance(actions, Mapping):
            raise TypeError(
                f"actions must be a dict {{agent name: 22-number array}} (PettingZoo's parallel API), got "
                f"{type(actions).__name__}; the agents are {self.agents}"
            )
        unknown = [a for a in actions if a not in self._index]
        if unknown:
            raise ValueError(f"actions has unknown agent(s) {unknown}; accepted: {self.agents}")
        checked = dict(
            zip(actions, validate_actions(list(actions.values()), "actions", list(actions)), strict=True)
        )
        acting = {a: act for a, act in checked.items() if swarm.due[self._index[a]]}
        if cfg.latency_mode == "measured":
            # Checked before any submit, so that a rejected step changes nothing and can be retried.
            untimed = [a for a in acting if a not in self._pending_times]
            if untimed:
                raise ValueError(
                    f"latency_mode='measured' needs set_compute_time(agent, seconds) before step() "
                    f"for every decision-due drone that acts; missing for {untimed}"
                )
        reported = [self._pending_times.get(agent) for agent in acting]
        latency = reported if cfg.latency_mode == "measured" else [cfg.compute_latency] * len(acting)
        swarm.submit_all([self._index[a] for a in acting], list(acting.values()), latency, reported)
        if cfg.latency_mode == "measured":
            for agent, seconds in self._pending_times.items():
                if agent not in checked:  # a reported attempt without a trajectory: a failed plan
                    swarm.fail(self._index[agent], seconds)
        self._pending_times = {}
        result = swarm.advance()
        self._last = result

        all_arrived = bool(swarm.arrived.all())
        terminated = all_arrived or (cfg.terminate_on_collision and result.any_collision)
        truncated = not terminated and (
            swarm.t >= cfg.max_time - 1e-9 or (self.max_cycles is not None and swarm.steps >= self.max_cycles)
        )
        obs = self._observations()
        rewards = self._rewards(result)
        infos = self._infos(result)
        terms = {a: terminated for a in self.agents}
        truncs = {a: truncated for a in self.agents}
        if terminated or truncated:
            self.agents = []
        if self.render_mode == "human":
            self.render()
        return obs, rewards, terms, truncs, infos

    def metrics(self) -> dict[str, float]:
        """The episode metrics so far (docs/environment.md#metrics)."""
        if self.swarm is None:
            raise RuntimeError("call reset() first")
        return self.swarm.metrics.summary()

    def render(self):
        if self.render_mode is None:
            import gymnasium

            gymnasium.logger.warn("render() called without a render_mode; pass render_mode=...")
            return None
        if self.swarm is None:
            raise RuntimeError("call reset() before render()")
        if self._renderer is None:
            from primer_env.render import Renderer

            self._renderer = Renderer(self.render_mode, self.config)
        return self._renderer.draw(self.swarm)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # -- helpers -----------------------------------------------------------------------------
    def _check_agent(self, agent: str, name: str) -> None:
        if agent not in self._index:
            raise ValueError(f"{name} must be one of {self.possible_agents}, got {agent!r}")

    def _observations(self) -> dict[str, dict[str, np.ndarray]]:
        if not self.agents:
            return {}
        batch = self.swarm.observe_all(self.max_obstacles, self.max_agents)
        batch = {k: v.astype(np.float32) for k, v in batch.items()}
        return {a: {k: v[self._index[a]] for k, v in batch.items()} for a in self.agents}

    def _infos(self, result: StepResult | None) -> dict[str, dict[str, float]]:
        swarm = self.swarm
        # Columns as lists of Python floats first: one conversion per column, not per entry.
        due, status = swarm.due.astype(float).tolist(), swarm.last_status.astype(float).tolist()
        arrived, compute = swarm.arrived.astype(float).tolist(), swarm.last_compute_time.tolist()
        lookahead, t = (swarm.t_a - swarm.t).tolist(), float(swarm.t)
        if result is None:
            fov = collision = transl = yaw = [0.0] * swarm.n
        else:
            outcomes = (result.in_fov_count, result.collision, result.transl_violation, result.yaw_violation)
            fov, collision, transl, yaw = (x.astype(float).tolist() for x in outcomes)
        out = {}
        for agent in self.agents:
            i = self._index[agent]
            out[agent] = {
                "decision_due": due[i],
                "plan_status": status[i],
                "in_fov": fov[i],
                "collision": collision[i],
                "transl_violation": transl[i],
                "yaw_violation": yaw[i],
                "compute_time": compute[i],
                "arrived": arrived[i],
                "lookahead": lookahead[i],
                "sim_time": t,
            }
        return out

    def _rewards(self, r: StepResult) -> dict[str, float]:
        cfg = self.config
        total = (
            cfg.reward_progress * r.progress
            + cfg.reward_arrival * r.arrived_now
            + cfg.reward_collision * r.collision
            + cfg.reward_violation * r.violation_frac
            + cfg.reward_fov * r.fov_frac
        )
        per_drone = total.tolist()
        return {a: per_drone[self._index[a]] for a in self.agents}


def _slots(name: str, requested: int | None, needed: int) -> int:
    if requested is None:
        return max(4, needed)
    if requested < needed:
        raise ValueError(f"{name}={requested} is fewer than the {needed} entities it must hold")
    return requested


def as_seed(seed: Any) -> int:
    """``seed`` as the Python int Gymnasium's seeding takes: NumPy integers are converted, anything
    else that is not a non-negative integer is refused by name."""
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"seed must be a non-negative integer or None, got {seed!r} ({type(seed).__name__})")
    if seed < 0:
        raise ValueError(f"seed must be a non-negative integer or None, got {seed}")
    return int(seed)
