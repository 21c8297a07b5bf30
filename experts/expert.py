"""``Expert.solve(obs) -> Label``: PARM / PARM* on one drone's observation, in any process."""

from __future__ import annotations

import time
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from experts.config import ExpertConfig
from experts.deadline import DeadlineExceeded, Worker, wait_for
from experts.guesses import (
    MAX_GUESSES,
    guess_ctrl,
    position_guesses,
    separating_planes,
    slot_boxes,
    total_time_guess,
    yaw_guess,
)
from experts.nlp import NUM_FREE, Solution, TrajectoryNLP
from experts.scene import Scene, inflated_half_sizes, scene_from_observation, within_planning_radius
from experts.solve_pool import SolvePool
from primer_env.core.bspline import BSpline
from primer_env.core.trajectory import (
    ACTION_DIM,
    POS_DEGREE,
    POS_SCALE,
    YAW_SCALE,
    action_from_duration,
    duration_from_action,
)
from primer_env.observation import HORIZON

FloatArray = NDArray[np.float64]
STATUSES = ("optimal", "feasible", "infeasible", "timeout", "error")
#: Two solutions are distinct when some position control point of one lies more than this (m)
#: from the other's, or their total times differ by more than :data:`DISTINCT_TIME`: guesses that
#: converge to the same local optimum differ by far less, and K trajectories the student imitates
#: should be K different ways to fly.
DISTINCT_M = 0.1
DISTINCT_TIME = 0.1  # s


@dataclass(frozen=True)
class Label:
    """An expert's answer for one observation.

    Attributes:
        actions: up to ``num_trajs`` trajectories in the env's 22-number encoding, best first,
            shape ``(k, 22)`` (``k = 0`` when nothing was solved; never NaN).
        costs: their costs, shape ``(k,)``.
        status: ``optimal`` (some solve converged), ``feasible`` (only acceptable-level solves),
            ``infeasible``, ``timeout`` or ``error``.
        solve_time: wall-clock seconds of the whole call.
        message: what went wrong, for ``error`` (and the IPOPT statuses otherwise).
        statuses: the status of each solved guess, in guess order.
        fewer: why the label holds fewer than the ``num_trajs`` distinct trajectories asked for
            (empty when it holds them all).
    """

    actions: FloatArray
    costs: FloatArray
    status: str
    solve_time: float
    message: str = ""
    statuses: tuple[str, ...] = field(default=())
    fewer: str = ""

    @property
    def ok(self) -> bool:
        return self.status in ("optimal", "feasible") and len(self.actions) > 0

    @staticmethod
    def failure(status: str, message: str, started: float) -> Label:
        return Label(np.zeros((0, ACTION_DIM)), np.zeros(0), status, time.perf_counter() - started, message)


class Expert:
    """PARM or PARM* (``config.variant``), with one compiled NLP per (obstacles, agents) shape.

    ``solve`` never raises on bad input or solver trouble: it returns a :class:`Label` with
    status ``error`` and a message, so a labeling worker survives. It returns by its deadline
    (``config.deadline``), with the solutions found by then or status ``timeout``.
    """

    def __init__(self, config: ExpertConfig | None = None) -> None:
        self.cfg = config or ExpertConfig()
        self._nlps: dict[tuple[int, int], TrajectoryNLP] = {}
        self._worker: Worker | None = None  # made on first use: a thread does not pickle
        self._pool: SolvePool | None = None  # likewise, with cfg.solve_processes > 1

    def __getstate__(self) -> dict:
        return {"cfg": self.cfg, "_nlps": {}, "_worker": None, "_pool": None}

    def _runner(self) -> _InThread | SolvePool:
        """Where guesses are solved: this process's CasADi thread, or the solve processes."""
        if self.cfg.solve_processes == 1:
            assert self._worker is not None
            return _InThread(self._worker)
        if self._pool is None:
            self._pool = SolvePool(self.cfg, self.cfg.solve_processes)
        return self._pool

    def close(self) -> None:
        """End the solve processes now (``solve_processes > 1``; otherwise they end with the
        expert or the interpreter). The next solve starts new ones."""
        if self._pool is not None:
            self._pool.close()
            self._pool = None

    def nlp(self, num_obstacles: int, num_agents: int) -> TrajectoryNLP:
        """The compiled problem for this many slots (built on first use, then reused)."""
        key = (num_obstacles, num_agents)
        if key not in self._nlps:
            self._nlps[key] = TrajectoryNLP(self.cfg, num_obstacles, num_agents)
        return self._nlps[key]

    @property
    def build_seconds(self) -> float:
        """The longest NLP build so far (seconds; each shape is built once)."""
        return max((nlp.build_seconds for nlp in self._nlps.values()), default=0.0)

    def solve(self, obs: dict, deadline: float | None = None) -> Label:
        """Label one observation within ``deadline`` seconds (default: ``config.deadline``)."""
        started = time.perf_counter()
        seconds = self.cfg.deadline if deadline is None else deadline
        if isinstance(seconds, bool) or not isinstance(seconds, (int, float)) or not seconds > 0:
            raise ValueError(f"deadline must be a number of seconds > 0, got {deadline!r}")
        try:
            scene = scene_from_observation(obs)
        except ValueError as exc:
            return Label.failure("error", str(exc), started)
        scene = within_planning_radius(scene, self.cfg.planning_radius)
        if self._worker is None:
            self._worker = Worker()
        try:
            return self._solve_scene(scene, started, started + seconds)
        except DeadlineExceeded:
            return Label.failure(
                "timeout",
                f"the problem for {scene.shape[0]} obstacles and {scene.shape[1]} drones was not built "
                f"within the {seconds:g} s deadline (its build goes on, for the next call)",
                started,
            )
        except Exception as exc:  # a solver failure must not kill a labeling pool
            return Label.failure("error", f"{type(exc).__name__}: {exc}", started)

    # -- internals -------------------------------------------------------------------------
    def slot_data(self, scene: Scene) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Per slot (obstacles, then agents): control points, inflated half-extents, speeds."""
        cfg = self.cfg
        ctrl = np.concatenate([scene.obstacle_ctrl, scene.agent_ctrl]).reshape(-1, 10, 3)
        half = inflated_half_sizes(scene, cfg).reshape(-1, 3)
        # Per-axis speed bound of each prediction: its derivative's control points bound it.
        speed = np.array(
            [np.abs(BSpline(c, POS_DEGREE, HORIZON).derivative().ctrl).max(axis=0) for c in ctrl]
        )
        return ctrl, half, speed.reshape(-1, 3)

    def _solve_scene(self, scene: Scene, started: float, deadline: float) -> Label:
        cfg = self.cfg
        assert self._worker is not None
        nlp = self._nlps.get(scene.shape) or self._worker.run(lambda: self.nlp(*scene.shape), deadline)
        ctrl, half, speed = self.slot_data(scene)
        total_t = total_time_guess(scene.goal, scene.start.v, cfg.limits.v, cfg.limits.a, cfg.time_factor)
        yaw = yaw_guess(scene.obstacle_ctrl, scene.goal)
        # Rank the candidate paths: those reaching farthest toward the goal first, among them the
        # clearest of the slots (the role of the original's graph search), then the shortest; the
        # shorter moves are fallbacks for when the far ones fail.
        candidates = []
        boxes = slot_boxes(total_t, ctrl, half, speed, cfg.obstacle_samples)
        for free in position_guesses(scene.goal, MAX_GUESSES, total_t, cfg.limits.v):
            planes, blocked = separating_planes(guess_ctrl(scene.start, free, total_t), boxes)
            to_goal = round(float(np.linalg.norm(free[-1] - scene.goal)), 1)
            length = float(np.sum(np.linalg.norm(np.diff(np.vstack([np.zeros(3), free]), axis=0), axis=1)))
            candidates.append((to_goal, blocked, length, free, planes))
        candidates.sort(key=lambda c: c[:3])
        found: list[tuple[float, FloatArray, str]] = []
        statuses, messages = [], []
        late = False  # the deadline cut the search short
        # Solve in rank order until num_trajs distinct converged solutions, trying a few more
        # guesses when some fail or repeat another; if all of those fail, the clearest remaining
        # guess gets one last try. A solve cut short by the iteration budget whose iterate meets
        # every constraint ("feasible") is kept, but does not stop the search: such iterates were
        # seen at 60-500x the cost of the next guess's converged solution (from rest, where the
        # straight guess can stall).
        budget = cfg.num_trajs + cfg.extra_guesses
        order = candidates[:budget] + sorted(candidates[budget:], key=lambda c: (c[1], c[0]))[:1]
        fixed_part = (scene.start.v, scene.start.a, scene.start.yaw_rate, scene.goal, ctrl, half, speed)

        def start_solve(rank: int) -> Any:
            """Hand guess ``rank`` to the runner (``None``: PARM's fixed planes leave no room)."""
            *_, free, planes = order[rank]
            fixed = {} if nlp.star else {"total_time": total_t, "planes": planes}
            params = nlp.pack_params(*fixed_part, **fixed)
            if not nlp.relaxation_feasible(params):
                return None
            return runner.submit(nlp, nlp.initial_point(free, yaw, total_t, planes), params)

        # With several solve processes the next guesses start whenever a process is idle, but
        # the results are read in rank order and the search stops where one process would have
        # stopped: the label is the same.
        runner = self._runner()
        started_solves: dict[int, Any] = {}
        ahead = 0  # the next rank to start

        def refill(needed: int) -> None:
            nonlocal ahead
            while ahead < len(order) and (ahead <= needed or runner.idle() > 0):
                started_solves[ahead] = start_solve(ahead)
                ahead += 1

        try:
            for tried in range(len(order)):
                converged = sum(status == "optimal" for *_, status in _distinct(found))
                if converged >= cfg.num_trajs or (tried >= budget and found):
                    break
                refill(tried)
                handle = started_solves.pop(tried)
                if handle is None:
                    statuses.append("infeasible")
                    messages.append("Infeasible_Linear_Relaxation")
                    continue
                try:
                    sol = runner.result(handle, deadline, lambda tried=tried: refill(tried))
                except DeadlineExceeded:
                    statuses.append("timeout")
                    messages.append("Deadline_Reached")
                    late = True
                    break
                statuses.append(sol.status)
                messages.append(sol.return_status)
                action = self.to_action(sol, total_t)
                if sol.status in ("optimal", "feasible") and np.all(np.abs(action) <= 1.0 + 1e-6):
                    found.append((sol.cost, np.clip(action, -1.0, 1.0), sol.status))
        finally:
            runner.stop_all()  # the solves started ahead and not needed
        kept = _distinct(found)[: cfg.num_trajs]
        if kept:
            status = "optimal" if any(s == "optimal" for _, _, s in kept) else "feasible"
        elif late or (statuses and all(s == "timeout" for s in statuses)):
            status = "timeout"
        elif "infeasible" in statuses or "timeout" in statuses:
            status = "infeasible"
        else:
            status = "error"
        return Label(
            actions=np.array([a for _, a, _ in kept]).reshape(-1, ACTION_DIM),
            costs=np.array([c for c, _, _ in kept]),
            status=status,
            solve_time=time.perf_counter() - started,
            message=", ".join(messages),
            statuses=tuple(statuses),
            fewer=_shortfall(len(kept), cfg.num_trajs, len(found), len(statuses)),
        )

    def to_action(self, sol: Solution, total_t: float) -> FloatArray:
        """The solution as the env's normalized action (frame f: start at 0, yaw 0)."""
        x = sol.x
        duration = float(x[NUM_FREE]) if self.cfg.variant == "parm_star" else total_t
        action = np.empty(ACTION_DIM)
        action[:15] = x[:15] / POS_SCALE
        action[15:21] = x[15:21] / YAW_SCALE
        action[21] = action_from_duration(duration)
        return action  # callers accept it within [-1, 1] up to the solver's round-off


class _InThread:
    """Guesses solved one at a time on the expert's CasADi thread (``solve_processes=1``); a
    solve still running at the deadline finishes there and its result is dropped. It is never
    idle for a guess ahead of need."""

    def __init__(self, worker: Worker) -> None:
        self._worker = worker

    def submit(self, nlp: TrajectoryNLP, x0: FloatArray, params: FloatArray) -> Future[Solution]:
        return self._worker.submit(lambda: nlp.solve(x0, params))

    def idle(self) -> int:
        return 0

    def result(self, future: Future[Solution], deadline: float, refill: Callable[[], None]) -> Solution:
        return wait_for(future, deadline)

    def stop_all(self) -> None:
        pass


def distinct(a: FloatArray, b: FloatArray) -> bool:
    """Whether two actions are different trajectories (:data:`DISTINCT_M`, :data:`DISTINCT_TIME`)."""
    apart = np.linalg.norm((a[:15] - b[:15]).reshape(5, 3) * POS_SCALE, axis=1).max() > DISTINCT_M
    return bool(apart or abs(duration_from_action(a[21]) - duration_from_action(b[21])) > DISTINCT_TIME)


def _distinct(found: list[tuple[float, FloatArray, str]]) -> list[tuple[float, FloatArray, str]]:
    """The solutions best first (converged before merely feasible, then by cost), each kept only
    if it is distinct from every one kept before it."""
    kept: list[tuple[float, FloatArray, str]] = []
    for item in sorted(found, key=lambda item: (item[2] != "optimal", item[0])):
        if all(distinct(item[1], other) for _, other, _ in kept):
            kept.append(item)
    return kept


def _shortfall(kept: int, asked: int, solved: int, tried: int) -> str:
    if kept >= asked:
        return ""
    return (
        f"{kept} distinct trajectories of the {asked} asked: of {tried} guesses solved, {solved} gave a "
        f"usable solution and {solved - kept} of those repeated another within {DISTINCT_M} m and "
        f"{DISTINCT_TIME} s"
    )
