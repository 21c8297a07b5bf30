"""An expert as a planner in the environment: observation in, action out, compute time reported."""

from __future__ import annotations

import logging
from collections import Counter
from collections.abc import Collection
from typing import Any

import numpy as np

from experts.config import override_lines, planning_config
from experts.expert import Expert, Label

_LOG = logging.getLogger(__name__)


class ExpertPlanner:
    """Drives decision-due drones with an :class:`Expert`.

    ``actions(env, obs, infos)`` solves every decision-due drone's observation, reports each solve's
    wall-clock time to the env (used as the plan's latency in ``latency_mode="measured"``) and
    returns the best trajectory of each successful label. A drone whose label failed gets no
    action and keeps flying its committed plan (then hovers).

    ``solve_statuses`` counts the IPOPT runs of those solves (one per initial guess) by status
    (``optimal``, ``feasible``, ``infeasible``, ``timeout``, ...; warm-up solves excluded): how
    often the expert's budget (``max_cpu_time``, ``max_iter``) cut a solve short, which is why its
    flights change with the machine's speed. Clear it to count anew.

    The expert must plan for the env's drone (its camera, limits and size: ``ExpertConfig.for_env``);
    an env that flies another raises ``ValueError``, unless the differing fields are listed in
    ``overrides`` (then a warning is logged once).
    """

    def __init__(self, expert: Expert, overrides: Collection[str] = ()) -> None:
        self.expert = expert
        self.overrides = tuple(overrides)
        self.last_labels: dict[str, Label] = {}
        self.solve_statuses: Counter[str] = Counter()
        self._checked: Any = None

    def warm_up(self, obs: dict) -> None:
        """Build the NLPs for these observations' shapes now, so that building (seconds, once per
        shape) is not reported as the first plans' compute time."""
        for o in obs.values():
            self.expert.solve(o)

    def actions(self, env: Any, obs: dict, infos: dict) -> dict[str, np.ndarray]:
        self._check(env.unwrapped.config)
        out = {}
        for agent in env.agents:
            if not infos[agent]["decision_due"]:
                continue
            label = self.expert.solve(obs[agent])
            self.last_labels[agent] = label
            self.solve_statuses.update(label.statuses)
            env.unwrapped.set_compute_time(agent, label.solve_time)
            if label.ok:
                out[agent] = label.actions[0]
        return out

    def _check(self, env_config: Any) -> None:
        """Refuse an env whose drone the expert does not plan for (``overrides`` excepted, logged)."""
        if env_config is self._checked:
            return
        planning_config(self.expert.cfg, env_config, self.overrides)
        for line in override_lines(self.expert.cfg, env_config):
            _LOG.warning(line)
        self._checked = env_config
