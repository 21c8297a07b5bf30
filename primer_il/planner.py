"""The student as a planner: one forward for every decision-due drone, then the shared selection."""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from experts.config import ExpertConfig
from experts.refinement import Refinement
from experts.selection import Repairs, select_checked
from primer_il.checkpoint import PRETRAINED_COMPANION
from primer_il.inference import DEFAULT_PRECISION, InferencePolicy, Precision
from primer_il.policy import StudentPolicy

#: Default weight of the smoothing repair. On the single trefoil (shipped policy, 20 test seeds)
#: it gave a mean cost of 28.1 against 62.6 without (travel 6.7 s against 8.9 s); weights 10-100
#: were within 1 of each other when tried (with the originals offered beside the repairs).
SMOOTHING = 30.0
#: Whether the student also proposes its candidates for the reflected observation
#: (:class:`~primer_il.inference.InferencePolicy`'s ``mirror``). Measured with the shipped policy,
#: single trefoil, against the same planner without it (paired per seed, episodes both finished):
#: 600 seeds from 1,000,000,000: -1.37 +- 0.50 of cost, travel 7.04 -> 6.73 s, 599 / 600 either
#: way; 600 seeds from 2,300,000,000: -0.56 +- 0.28, 597 -> 599 / 600; see docs/training/README.md.
#: It costs about 0.2 ms per replan (1.22 against 1.02 ms, ``python -m primer_il.bench latency``).
MIRROR = True
#: Whether the pick is refined by the selection's local search (:mod:`experts.refinement`: 8
#: trials per round, 0.2 m of extra clearance from the predicted obstacles). Off until every
#: benchmark suite has been flown with it. Measured with the shipped policy against the same
#: planner without it, on fresh seeds under rules written first (docs/results/checks/s23):
#: single trefoil 398 / 400 against 400 / 400, 0.43 s faster, paired cost -0.78 +- 0.36; 3 + 2
#: exchange 591 / 600 against 588 / 600; 1 + 2 exchange 893 / 900 against 890 / 900; full step
#: 1.78 / 2.68 / 3.01 ms per drone among 1 / 8 / 32 drones. With 32 trials per round it took
#: 7.43 ms among 8 drones, over the 5 ms budget.
REFINE = False
#: Clearance (m) that the selection prefers around the predicted obstacles (``Repairs.clearance``:
#: the pick with the obstacles' boxes grown by it when one is feasible so, else the ordinary
#: pick). Part of the shipped planner since ``s27``, with :data:`COMPANIONS`. Alone, on the shipped
#: policy and on fresh sets under a rule written first (docs/results/checks/s27), it did not make
#: the planner measurably safer: 1,886 against 1,887 successes over 400 single trefoils and 600 +
#: 900 exchanges, 0.06 s slower on the single trefoil. With the companion it is what the rule
#: measured (the companion alone, clearance 0.1: 1,874 against 1,887).
CLEARANCE = 0.1
#: Checkpoints of the networks whose candidates the shipped planner proposes beside the policy's
#: (``StudentPlanner(companions=...)``): :data:`primer_il.checkpoint.PRETRAINED_COMPANION`, a
#: network fitted afresh on 24 DAgger rounds' data (``dagger.refit_epochs=40``). Measured with
#: :data:`CLEARANCE` against the shipped policy alone, on fresh sets under a rule written first
#: (docs/results/checks/s27/rule.txt): 1,880 against 1,876 successes over 400 single trefoils and
#: 600 + 900 exchanges, the single trefoil's paired cost -1.24 +- 0.36 (0.30 s faster), the
#: exchanges 0.06-0.08 s faster. It costs about 0.65 ms more per replan with the clearance (two
#: forwards, twice the candidates): 1.61-1.67 against 0.96-1.00 ms, ``python -m primer_il.bench
#: latency --shipped`` against the policy alone, taking turns (2026-12-22).
COMPANIONS: tuple[str, ...] = (str(PRETRAINED_COMPANION),)


class StudentPlanner:
    """Drives decision-due drones with a :class:`StudentPolicy`.

    ``propose(observations)`` returns the K candidates of each observation (each drone's forward
    on its own observation, as on board); ``actions(env, obs, infos)`` picks each due drone's
    trajectory with :func:`experts.selection.select_checked` (a candidate, or a repaired
    candidate) and reports its compute time to the env: the forwards' time divided among the due
    drones, plus the drone's own selection. With ``keep_when_infeasible`` (the default) a drone whose best
    candidate collides with a predicted obstacle or drone, or exceeds a limit, gets no action: it
    keeps flying its committed plan, as with an expert whose solve failed (in
    ``latency_mode="measured"`` the attempt still costs its compute time; a drone already inside
    an inflated box flies the least-penetrating candidate instead). Measured before the
    selection's limit test was made rotation-invariant, on 100 seeded 3 + 2 exchanges
    (``runs/mix2``): success 96 -> 97 %, travel 6.66 -> 6.47 s, translational violations
    0.87 -> 0.59 % of the samples (a plan that starts above a limit, inherited from a violating
    one, cannot get back under it at once, so one violating choice led to more); on the single
    trefoil no difference beyond the closed loop's noise (mean cost 29.2 against 28.3 on 20
    seeds, 29.4 against 29.6 on 50).

    The network runs as an :class:`~primer_il.inference.InferencePolicy` copy taken at
    construction (``precision`` ``"int8"`` by default, or ``"fp32"``). ``smoothing`` is the weight
    of the jerk repair applied to the candidates before the selection (:mod:`experts.smoothing`;
    ``0`` leaves them as the network made them). ``retime`` and ``snap_to_goal`` (both on by
    default) are the selection's other repairs (:mod:`experts.selection`): each candidate is also
    offered retimed to its limits, and the candidates' end points are moved onto the goal;
    ``shrink`` (off by default) also shrinks the copies that T_MAX cannot slow down enough.
    ``refine`` (:data:`REFINE`, off) searches around the pick for a trajectory that scores lower
    with the obstacles' boxes grown by 0.2 m and is as feasible (:mod:`experts.refinement`).
    ``clearance`` (:data:`CLEARANCE`, m) makes the pick keep that much room from the predicted
    obstacles where some candidate can (:class:`~experts.selection.Repairs`).
    ``companions`` are further networks whose candidates are proposed beside ``policy``'s (each
    with its mirrored ones), in one pool for the selection: students trained differently err
    differently, and the selection keeps whichever candidate scores best.
    ``mirror`` (:data:`MIRROR`) doubles the candidates with the network's answers to the
    reflected observation, reflected back (:mod:`primer_il.inference`). Measured
    with ``runs/mix2/policy.pt`` against both off, single trefoil, 50 seeds (1,000,000,000..):
    travel 7.80 -> 6.90 s, median cost 30.4 -> 28.7, 100 % success either way; 3 + 2 exchange
    (``paper_multi``'s env, 50 seeds): success 94 -> 98 %, travel 6.78 -> 5.98 s.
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
    ) -> None:
        self.networks = [InferencePolicy(p, precision, mirror) for p in (policy, *companions)]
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

    def choose(self, obs: dict, candidates: np.ndarray) -> np.ndarray | None:
        """The action to fly from ``candidates``, or ``None`` to keep the committed plan."""
        pick = select_checked(obs, candidates, self.selection_config, self.repairs)
        return pick.action if pick.feasible or not self.keep_when_infeasible else None

    def actions(self, env: Any, obs: dict, infos: dict) -> dict[str, np.ndarray]:
        due = [a for a in env.agents if infos[a]["decision_due"]]
        if not due:
            return {}
        started = time.perf_counter()
        candidates = self.propose([obs[a] for a in due])
        share = (time.perf_counter() - started) / len(due)
        out = {}
        for agent, cand in zip(due, candidates, strict=True):
            t0 = time.perf_counter()
            action = self.choose(obs[agent], cand)
            if action is not None:
                out[agent] = action
            self.last_compute_time[agent] = share + time.perf_counter() - t0
            env.unwrapped.set_compute_time(agent, self.last_compute_time[agent])
        return out
