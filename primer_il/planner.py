"""The student as a planner: one forward for every decision-due drone, then the shared selection."""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from experts.config import ExpertConfig, planning_config
from experts.refinement import Refinement
from experts.selection import Repairs, select_checked
from primer_il.checkpoint import PRETRAINED_COMPANION
from primer_il.inference import DEFAULT_PRECISION, InferencePolicy, Precision
from primer_il.policy import StudentPolicy

#: Default weight of the smoothing repair (:mod:`experts.smoothing`): without it the network's
#: control-point error becomes jerk far over the limit near the goal and the drone creeps in;
#: weights 10-100 fly alike.
SMOOTHING = 30.0
#: Whether the student also proposes its candidates for the reflected observation
#: (:class:`~primer_il.inference.InferencePolicy`'s ``mirror``): an exact symmetry of the
#: problem, which lowers the cost and the travel time for about 0.2 ms per replan.
MIRROR = True
#: Whether the pick is refined by the selection's local search (:mod:`experts.refinement`). Off:
#: it flies faster but moved none of the benchmark's missed targets (docs/design.md#the-selection).
REFINE = False
#: Clearance (m) that the selection prefers around the predicted obstacles (``Repairs.clearance``:
#: the pick with the obstacles' boxes grown by it when one is feasible so, else the ordinary
#: pick). Part of the shipped planner, with :data:`COMPANIONS`.
CLEARANCE = 0.1
#: Checkpoints of the networks whose candidates the shipped planner proposes beside the policy's
#: (``StudentPlanner(companions=...)``): :data:`primer_il.checkpoint.PRETRAINED_COMPANION`, a
#: network fitted afresh on 24 DAgger rounds' data (``dagger.refit_epochs=40``). With
#: :data:`CLEARANCE` the pair flies better than the policy alone (docs/planners.md), for about
#: 0.65 ms more per replan.
COMPANIONS: tuple[str, ...] = (str(PRETRAINED_COMPANION),)


class StudentPlanner:
    """Drives decision-due drones with a :class:`StudentPolicy`.

    ``propose(observations)`` returns the K candidates of each observation (each drone's forward
    on its own observation, as on board); ``actions(env, obs, infos)`` picks each due drone's
    trajectory with :func:`experts.selection.select_checked` (a candidate, or a repaired
    candidate) and reports its compute time to the env: the forwards' time divided among the due
    drones, plus the drone's own selection. With ``keep_when_infeasible`` (the default) a drone
    whose best candidate collides with a predicted obstacle or drone, or exceeds a limit, gets no
    action: it keeps flying its committed plan, as with an expert whose solve failed (in
    ``latency_mode="measured"`` the attempt still costs its compute time; a drone already inside
    an inflated box flies the least-penetrating candidate instead). A plan that starts above a
    limit cannot get back under it at once, so one violating choice would lead to more.

    The network runs as an :class:`~primer_il.inference.InferencePolicy` copy taken at
    construction (``precision`` ``"int8"`` by default, or ``"fp32"``; ``device`` ``"cpu"`` by
    default, or a GPU for fp32: :class:`~primer_il.inference.InferencePolicy`). ``smoothing``,
    ``retime``, ``snap_to_goal``, ``shrink``, ``refine`` and ``clearance`` are the selection's
    repairs (:class:`~experts.selection.Repairs`, docs/design.md#the-selection; ``smoothing=0``
    leaves the candidates as the network made them). ``companions`` are further networks whose
    candidates are proposed beside ``policy``'s (each with its mirrored ones), in one pool for the
    selection: students trained differently err differently, and the selection keeps whichever
    candidate scores best. ``mirror`` (:data:`MIRROR`) doubles the candidates with the network's
    answers to the reflected observation, reflected back (:mod:`primer_il.inference`). In an
    env, the selection scores with that env's drone (camera, limits, size); a ``selection_config``
    that has another must list the differing fields in ``overrides``
    (:func:`experts.config.planning_config`).
    """

    def __init__(
        self,
        policy: StudentPolicy,
        selection_config: ExpertConfig | None = None,
        precision: Precision = DEFAULT_PRECISION,
        smoothing: float = SMOOTHING,
        keep_when_infeasible: bool = True,
        retime: bool = True,
        snap_to_goal: bool = True,
        shrink: bool = False,
        mirror: bool = MIRROR,
        refine: bool = REFINE,
        clearance: float = CLEARANCE,
        companions: Sequence[StudentPolicy] = (),
        device: str = "cpu",
        overrides: Sequence[str] = (),
    ) -> None:
        self.networks = [InferencePolicy(p, precision, mirror, device) for p in (policy, *companions)]
        self.network = self.networks[0]
        self.selection_config = selection_config
        self.repairs = Repairs(
            float(smoothing),
            bool(retime),
            bool(snap_to_goal),
            bool(shrink),
            Refinement() if refine else None,
            float(clearance),
        )
        self.keep_when_infeasible = bool(keep_when_infeasible)
        self.last_compute_time: dict[str, float] = {}
        self.overrides = tuple(overrides)
        self._flying: tuple[Any, ExpertConfig] | None = None

    def warm_up(self, observations: dict[str, dict]) -> None:
        """Run the network and the selection once (first calls compile and allocate)."""
        for obs in observations.values():
            self.choose(obs, self.propose([obs])[0])

    def propose(self, observations: list[dict]) -> np.ndarray:
        """Candidates ``(n, K, 22)`` (``2K`` with ``mirror``; float64, within [-1, 1]) for ``n``
        observations; with ``companions``, each network's in turn along the second axis."""
        if len(self.networks) == 1:
            return self.network(observations)
        return np.concatenate([net(observations) for net in self.networks], axis=1)

    def choose(
        self, obs: dict, candidates: np.ndarray, config: ExpertConfig | None = None
    ) -> np.ndarray | None:
        """The action to fly from ``candidates``, or ``None`` to keep the committed plan; scored
        with ``config`` (default: the planner's selection config)."""
        pick = select_checked(obs, candidates, config or self.selection_config, self.repairs)
        return pick.action if pick.feasible or not self.keep_when_infeasible else None

    def actions(self, env: Any, obs: dict, infos: dict) -> dict[str, np.ndarray]:
        due = [a for a in env.agents if infos[a]["decision_due"]]
        if not due:
            return {}
        config = self._config_for(env.unwrapped.config)
        started = time.perf_counter()
        candidates = self.propose([obs[a] for a in due])
        share = (time.perf_counter() - started) / len(due)
        out = {}
        for agent, cand in zip(due, candidates, strict=True):
            t0 = time.perf_counter()
            action = self.choose(obs[agent], cand, config)
            if action is not None:
                out[agent] = action
            self.last_compute_time[agent] = share + time.perf_counter() - t0
            env.unwrapped.set_compute_time(agent, self.last_compute_time[agent])
        return out

    def _config_for(self, env_config: Any) -> ExpertConfig:
        """The selection's config in this env: its drone's camera, limits and size
        (:func:`experts.config.planning_config`)."""
        if self._flying is None or self._flying[0] is not env_config:
            self._flying = (env_config, planning_config(self.selection_config, env_config, self.overrides))
        return self._flying[1]
