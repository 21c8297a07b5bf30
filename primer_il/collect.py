"""One DAgger round's rollouts: the beta-mixture flies, the expert labels every decision state.

Several environments run side by side so that each step's decision-due observations (one per
due drone per environment) go to the labeling executor together, which is where the parallel
workers pay off. For every due drone, the expert's best trajectory is flown with probability
``beta`` and the student's selected candidate otherwise (the mixture is drawn per drone per
decision). When the drawn planner has nothing to offer (a failed label, or no student yet) the
other one is used; with neither, the drone keeps its committed plan.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

import primer_env
from experts.expert import STATUSES, Label
from primer_env.observation import OBS_KEYS
from primer_il.executors import Executor
from primer_il.faults import kill_point
from primer_il.planner import StudentPlanner
from primer_il.policy import stack_slots

#: Observations labeled together when no label decides an action (``beta == 0``).
LABEL_BATCH = 64


@dataclass
class RoundStats:
    """What a round's rollouts did (for logging)."""

    labels: int = 0
    failures: int = 0
    solve_times: list[float] = field(default_factory=list)
    expert_decisions: int = 0
    student_decisions: int = 0
    episodes: list[dict[str, float]] = field(default_factory=list)

    @property
    def failure_rate(self) -> float:
        return self.failures / self.labels if self.labels else 0.0


class _Buffer:
    """Decision states and their labels, as the columns of a shard."""

    def __init__(self, num_trajs: int) -> None:
        self.num_trajs = num_trajs
        self.rows: dict[str, list[np.ndarray]] = {}

    def add(self, obs: dict, label: Label) -> None:
        k = min(len(label.actions), self.num_trajs)
        actions = np.zeros((self.num_trajs, 22), np.float32)
        costs = np.zeros(self.num_trajs, np.float32)
        mask = np.zeros(self.num_trajs, np.float32)
        if label.ok:
            actions[:k], costs[:k], mask[:k] = label.actions[:k], label.costs[:k], 1.0
        row = {key: np.asarray(obs[key], np.float32) for key in OBS_KEYS}
        row |= {"expert_actions": actions, "expert_mask": mask, "expert_costs": costs}
        row["status"] = np.int8(STATUSES.index(label.status))
        row["solve_time"] = np.float32(label.solve_time)
        for key, val in row.items():
            self.rows.setdefault(key, []).append(val)

    def arrays(self) -> dict[str, np.ndarray]:
        if not self.rows:
            raise ValueError("the round collected no decision state")
        # Slot sets may differ in size between environment variants.
        slots = set(OBS_KEYS) - {"own"}
        return {key: stack_slots(vals) if key in slots else np.stack(vals) for key, vals in self.rows.items()}


def collect(
    env_kwargs: dict | Sequence[dict],
    seeds: Sequence[int],
    executor: Executor,
    student: StudentPlanner | None,
    beta: float,
    rng: np.random.Generator,
    num_trajs: int,
    parallel_envs: int = 8,
    on_step: Callable[[int], None] | None = None,
    on_episode: Callable[[], None] | None = None,
) -> tuple[dict[str, np.ndarray], RoundStats]:
    """Fly one episode per seed with the mixture; returns the shard arrays and the stats.

    ``env_kwargs`` is one environment's arguments, or a list of variants: parallel environment
    ``i`` is built from variant ``i % len(variants)`` (slot sets are zero-padded to one width).

    ``on_step(n)`` is called after each step with the number of labels it recorded, ``on_episode()``
    after each finished episode (progress bars).

    With ``beta == 0`` the student flies every decision and a label decides nothing in the
    episode, so the observations are labeled in batches of :data:`LABEL_BATCH` across steps
    and environments: spread over many states, a batch keeps every worker busy, where one step's
    few states leave workers waiting on the slowest. The data are the same, in the same order.
    """
    if not 0.0 <= beta <= 1.0:
        raise ValueError(f"beta must be in [0, 1], got {beta}")
    if student is None and beta < 1.0:
        raise ValueError("a student is needed when beta < 1")
    buffer, stats = _Buffer(num_trajs), RoundStats()
    queue = list(seeds)
    variants = [env_kwargs] if isinstance(env_kwargs, dict) else list(env_kwargs)
    if not variants:
        raise ValueError("env_kwargs must be a dict or a non-empty list of dicts")
    count = min(parallel_envs, len(queue))
    envs = [primer_env.parallel_env(**variants[i % len(variants)]) for i in range(count)]
    state: list[tuple[dict, dict] | None] = [None] * len(envs)

    def start(i: int) -> None:
        state[i] = envs[i].reset(seed=int(queue.pop(0))) if queue else None

    for i in range(len(envs)):
        start(i)
    deferred = beta == 0.0
    unlabeled: list[dict] = []

    def record(obs: dict, label: Label) -> None:
        buffer.add(obs, label)
        stats.labels += 1
        stats.failures += not label.ok
        stats.solve_times.append(label.solve_time)

    def label_all() -> list[Label]:
        """Label and record the observations waiting, in order."""
        labels = executor.map(unlabeled) if unlabeled else []
        for obs, label in zip(unlabeled, labels, strict=True):
            record(obs, label)
        unlabeled.clear()
        kill_point("labeling")
        return labels

    while any(s is not None for s in state):
        labeled_before = stats.labels
        due = [
            (i, agent)
            for i, s in enumerate(state)
            if s is not None
            for agent in envs[i].agents
            if s[1][agent]["decision_due"]
        ]
        observations = [state[i][0][agent] for i, agent in due]  # type: ignore[index]
        unlabeled.extend(observations)
        labels: list[Label | None] = [None] * len(observations)
        if not deferred:
            labels = list(label_all())
        elif len(unlabeled) >= LABEL_BATCH:
            label_all()
        candidates = student.propose(observations) if student is not None and observations else None
        actions: list[dict[str, np.ndarray]] = [{} for _ in envs]
        for n, ((i, agent), obs, label) in enumerate(zip(due, observations, labels, strict=True)):
            use_expert = rng.random() < beta
            if candidates is not None and (label is None or not use_expert or not label.ok):
                action = student.choose(obs, candidates[n])  # type: ignore[union-attr]
                if action is not None:  # None: the student keeps the committed plan
                    actions[i][agent] = action
                stats.student_decisions += 1  # a kept plan is the student's decision too
            elif label.ok:
                actions[i][agent] = label.actions[0]
                stats.expert_decisions += 1
        for i, env in enumerate(envs):
            if state[i] is None:
                continue
            obs, _, _, _, infos = env.step(actions[i])
            state[i] = (obs, infos)
            if not env.agents:
                stats.episodes.append(env.metrics())
                start(i)
                if on_episode is not None:
                    on_episode()
        if on_step is not None:
            on_step(stats.labels - labeled_before)
        kill_point("rollout")
    if unlabeled:
        labeled_before = stats.labels
        label_all()
        if on_step is not None:
            on_step(stats.labels - labeled_before)
    for env in envs:
        env.close()
    return buffer.arrays(), stats
