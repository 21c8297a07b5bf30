"""DAgger: roll out the beta-mixture, label every decision state with the expert, retrain, repeat.

Round ``r`` (docs/training.md#what-a-round-does):

1. ``beta_r`` from the schedule (linear by default: 1, 1 - 1/n, ..., 0 after ``beta_rounds``);
2. fly ``episodes_per_round`` training episodes with the mixture; the expert labels *every*
   decision state (:mod:`primer_il.collect`); the round's data becomes one shard;
3. retrain on all shards so far (Adam, the Hungarian loss with ``alpha`` on the yaw term);
4. evaluate the student on held-out seeds (success, FOV rate, travel time, compute time, cost);
5. write the checkpoint, then ``state.json``; a round is complete once ``state.json`` says so.

After the last round, ``policy.pt`` is the round that did best on the held-out evaluation
(:meth:`DaggerRun.finish`).

A killed run restarted on the same directory resumes after its last complete round: the
directory is checked whole first (:mod:`primer_il.rundir`: state, settings, shards, every
checkpoint), then the last round's checkpoint is reloaded, every shard in the manifest is kept (a
round whose shard was written but whose training was cut short is retrained, not re-collected)
and the run continues. Every round draws its randomness from
``(seed, round)``, one stream for the rollouts and one for training, so a resumed run makes the
same data and the same policy as an uninterrupted one wherever it was killed
(``tests/primer_il/test_faults.py`` kills it at each point of :data:`primer_il.faults.POINTS`).
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from experts.config import PHYSICAL, ExpertConfig, planning_config
from primer_env.bounds import check_memory
from primer_env.config import EnvConfig
from primer_env.scenarios import counts
from primer_il import checkpoint, rundir
from primer_il.collect import collect
from primer_il.dataset import ShardStore, write_sealed_json
from primer_il.device import resolve_device
from primer_il.evaluation import fly, summarize
from primer_il.executors import Executor
from primer_il.faults import kill_point
from primer_il.jsonfile import dumps
from primer_il.planner import StudentPlanner
from primer_il.policy import PolicyConfig, StudentPolicy
from primer_il.trainer import fit, labeled_tensors

BETA_SCHEDULES = ("linear", "exponential", "expert_only")
LR_SCHEDULES = ("constant", "cosine")
#: Training episodes of run seed s use seeds from s * SEED_STRIDE up; evaluation seeds must lie above.
SEED_STRIDE = 100_000


@dataclass
class DaggerConfig:
    """The DAgger loop. The defaults are the default run's (``configs/dagger/default.yaml``, which
    a test holds equal to them).

    Args:
        rounds: number of rounds (each: rollouts, labels, retraining, evaluation, checkpoint).
        episodes_per_round: training episodes flown per round.
        parallel_envs: environments stepped side by side (their due states are labeled together).
        beta_schedule: ``"linear"`` (beta = max(0, 1 - r / beta_rounds)), ``"exponential"``
            (beta = beta_decay ** r) or ``"expert_only"`` (beta = 1: behaviour cloning).
        beta_rounds: rounds over which the linear schedule goes from 1 to 0.
        beta_decay: factor of the exponential schedule, in (0, 1).
        epochs: passes over the whole aggregated dataset per round.
        batch_size / lr / weight_decay: Adam mini-batch training.
        lr_schedule: ``"constant"`` (``lr`` throughout) or ``"cosine"`` (each round's training
            starts at ``lr`` and decays to ``lr_min`` along a half cosine; it restarts every round,
            so new data is taken in at the full rate and a resumed run follows the same schedule).
        lr_min: the cosine schedule's final learning rate, in (0, lr].
        alpha: weight of the yaw term of the loss (the paper's 70).
        pos_weight: weight of the position term (1: the paper's loss). With
            alpha applied, position gets 1/alpha of yaw's weight though both are scaled alike;
            the default 200 cuts the held-out position error from 0.55 to 0.24 m per
            control point, and the yaw and time errors too (docs/design.md#the-student).
        mirror_prob: probability that a training sample is reflected y -> -y (an exact symmetry
            of the problem, :mod:`primer_il.augment`); 0 disables it.
        eval_episodes: held-out episodes flown by the student after each round (0: none).
        eval_seed: first held-out seed (must lie above every training seed).
        shrink: the selection's ``shrink`` repair (:class:`experts.selection.Repairs`) in the
            student's rollouts and validation flights, so that a policy meant to fly with it is
            trained and picked on the states it visits with it (off: the shipped planner's default).
        refine: the selection's local search around the pick (:mod:`experts.refinement`) in the
            student's rollouts and validation flights. Off by default, as in the shipped planner.
        refit_epochs: after the last round, fit a fresh network (the run's initial weights and
            input normalization) once on every round's data for this many passes and write it
            to ``refit.pt`` beside ``policy.pt`` (0: none). DAgger trains one network on and on,
            each round restarting the schedule on the same weights; over long runs a fresh fit
            on the same data scores better than any round.
    """

    rounds: int = 12
    episodes_per_round: int = 12
    parallel_envs: int = 8
    beta_schedule: str = "linear"
    beta_rounds: int = 4
    beta_decay: float = 0.5
    epochs: int = 20
    batch_size: int = 64
    lr: float = 1e-3
    lr_schedule: str = "cosine"
    lr_min: float = 1e-5
    weight_decay: float = 0.0
    alpha: float = 70.0
    pos_weight: float = 200.0
    mirror_prob: float = 0.5
    eval_episodes: int = 50
    eval_seed: int = 1_000_000_000
    shrink: bool = False
    refine: bool = False
    refit_epochs: int = 0

    def __post_init__(self) -> None:
        for name in ("rounds", "episodes_per_round", "parallel_envs", "beta_rounds", "epochs", "batch_size"):
            val = getattr(self, name)
            if not isinstance(val, int) or isinstance(val, bool) or val < 1:
                raise ValueError(f"dagger.{name} must be an integer >= 1, got {val!r}")
        for name in ("eval_episodes", "refit_epochs"):
            val = getattr(self, name)
            if not isinstance(val, int) or isinstance(val, bool) or val < 0:
                raise ValueError(f"dagger.{name} must be an integer >= 0, got {val!r}")
        for name in ("shrink", "refine"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"dagger.{name} must be true or false, got {getattr(self, name)!r}")
        if self.beta_schedule not in BETA_SCHEDULES:
            raise ValueError(
                f"dagger.beta_schedule must be one of {BETA_SCHEDULES}, got {self.beta_schedule!r}"
            )
        if not 0.0 < self.beta_decay < 1.0:
            raise ValueError(f"dagger.beta_decay must be in (0, 1), got {self.beta_decay}")
        if not (np.isfinite(self.lr) and self.lr > 0):
            raise ValueError(f"dagger.lr must be a finite number > 0, got {self.lr}")
        if self.lr_schedule not in LR_SCHEDULES:
            raise ValueError(f"dagger.lr_schedule must be one of {LR_SCHEDULES}, got {self.lr_schedule!r}")
        if not (np.isfinite(self.lr_min) and 0 < self.lr_min <= self.lr):
            raise ValueError(f"dagger.lr_min must be in (0, lr = {self.lr}], got {self.lr_min}")
        if not (np.isfinite(self.weight_decay) and self.weight_decay >= 0):
            raise ValueError(f"dagger.weight_decay must be a finite number >= 0, got {self.weight_decay}")
        if not 0.0 <= self.mirror_prob <= 1.0:
            raise ValueError(f"dagger.mirror_prob must be in [0, 1], got {self.mirror_prob}")
        for name in ("alpha", "pos_weight"):
            val = getattr(self, name)
            if not (np.isfinite(val) and val >= 0):
                raise ValueError(f"dagger.{name} must be a finite number >= 0, got {val}")

    def lr_at(self, progress: float) -> float:
        """The learning rate after a fraction ``progress`` in [0, 1] of a round's training."""
        if self.lr_schedule == "constant":
            return self.lr
        return self.lr_min + 0.5 * (self.lr - self.lr_min) * (1.0 + math.cos(math.pi * progress))

    def beta(self, round_index: int) -> float:
        """The probability that the expert flies a decision in round ``round_index``."""
        if self.beta_schedule == "linear":
            return max(0.0, 1.0 - round_index / self.beta_rounds)
        if self.beta_schedule == "exponential":
            return self.beta_decay**round_index
        return 1.0

    def training_seeds(self, run_seed: int, round_index: int) -> list[int]:
        first = run_seed * SEED_STRIDE + round_index * self.episodes_per_round
        return list(range(first, first + self.episodes_per_round))

    def eval_seeds(self) -> list[int]:
        return list(range(self.eval_seed, self.eval_seed + self.eval_episodes))


@dataclass(frozen=True)
class TrainSettings:
    """Everything a DAgger run needs (the validated form of the Hydra config)."""

    env: EnvConfig
    eval_env: EnvConfig
    expert: ExpertConfig
    policy: PolicyConfig
    dagger: DaggerConfig
    seed: int = 0
    env_mix: tuple[EnvConfig, ...] = ()  # training-env variants (empty: ``env`` only)
    device: str = "auto"  # where the network trains (primer_il.device); rollouts fly on the CPU
    #: torch threads of the main process: recorded with the run, since they can change a
    #: reduction's rounding and so the weights a resumed run makes.
    torch_threads: int = 2
    #: The expert's physical settings (``experts.config.PHYSICAL``) set on purpose to differ from
    #: the env's; any other difference is refused (the expert would label another drone).
    expert_overrides: tuple[str, ...] = ()

    def record(self) -> dict[str, Any]:
        """These settings as JSON data, as a run records them (:mod:`primer_il.rundir`)."""
        return json.loads(dumps(dataclasses.asdict(self)))

    def __post_init__(self) -> None:
        if not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed must be an integer >= 0, got {self.seed!r}")
        threads = self.torch_threads
        if not isinstance(threads, int) or isinstance(threads, bool) or threads < 1:
            raise ValueError(f"torch_threads must be an integer >= 1, got {self.torch_threads!r}")
        last_train = self.dagger.training_seeds(self.seed, self.dagger.rounds - 1)[-1]
        if self.dagger.eval_episodes and self.dagger.eval_seed <= last_train:
            raise ValueError(
                f"dagger.eval_seed must exceed the last training seed ({last_train}) so that evaluation "
                f"episodes are held out, got {self.dagger.eval_seed}"
            )
        others = [("eval_env", self.eval_env), *((f"mix variant {i}", e) for i, e in enumerate(self.env_mix))]
        for name, other in others:
            differ = [f for f in PHYSICAL.values() if getattr(other, f) != getattr(self.env, f)]
            if differ:
                raise ValueError(
                    f"{name} differs from env in {', '.join(differ)}: one expert labels every environment "
                    "of a run, so they share the drone's camera, limits and size"
                )
        planning_config(self.expert, self.env, self.expert_overrides)  # the expert's drone is env's
        for name, env in (("env", self.env), *((f"mix variant {i}", e) for i, e in enumerate(self.env_mix))):
            check_memory(f"{name}.num_drones", counts(env)[0], copies=self.dagger.parallel_envs)
        if self.expert.num_trajs > self.policy.num_candidates:
            raise ValueError(
                f"expert.num_trajs ({self.expert.num_trajs}) must not exceed policy.num_candidates "
                f"({self.policy.num_candidates}): each expert solution needs a candidate to match"
            )


Logger = Callable[[str, float, int], None]


class DaggerRun:
    """One run directory: shards, checkpoints, ``state.json``, ``policy.pt``."""

    def __init__(
        self, settings: TrainSettings, out_dir: str | Path, executor: Executor, rebuild_manifest: bool = False
    ) -> None:
        """Open ``out_dir``: a new run, or the run it holds after :func:`primer_il.rundir.open_run`
        checked it whole (``rebuild_manifest``: make the shard manifest again from the shards)."""
        self.s = settings
        self.out = Path(out_dir)
        self.executor = executor
        self.out.mkdir(parents=True, exist_ok=True)
        self.store = ShardStore(self.out / "shards")
        self.state_path = self.out / rundir.STATE
        self.device = resolve_device(settings.device)
        torch.manual_seed(settings.seed)
        self.policy = StudentPolicy(settings.policy).to(self.device)
        self.optimizer = self._optimizer(self.policy)
        self.state: dict[str, Any] = rundir.open_run(
            self.out, self.store, settings.record(), rebuild_manifest
        )
        # Shards beyond the last complete round are kept (their round is retrained, not re-flown);
        # a round is written once, so none can be duplicated. open_run verified every checkpoint.
        if self.completed_rounds:
            data = checkpoint.load(rundir.checkpoint_path(self.out, self.completed_rounds - 1))
            self.policy.load_state_dict(data["state_dict"])
            self.optimizer.load_state_dict(data["optimizer"])

    @property
    def completed_rounds(self) -> int:
        return int(self.state["completed_rounds"])

    def _verified_checkpoint(self, round_index: int) -> Path:
        """Round ``round_index``'s checkpoint path, after checking it against its recorded checksum."""
        path = rundir.checkpoint_path(self.out, round_index)
        checkpoint.verify(path, self.state["history"][round_index]["checkpoint_sha256"])
        return path

    def run(
        self,
        log: Logger | None = None,
        progress: Any = None,
        after_round: Callable[[dict[str, Any]], None] | None = None,
        sync: Callable[[], None] | None = None,
    ) -> int:
        """Run the remaining rounds, then :meth:`finish`; returns the round chosen for ``policy.pt``.

        ``log(tag, value, step)`` receives the per-batch ``train/*`` losses (step: optimizer step)
        as they come, and each round's other figures (step: round) once the round is complete,
        when they are also in its history entry (``scalars``). ``sync`` is called just before a
        round is recorded complete: a logger that buffers flushes there, so that a kill after it
        loses none of that round's losses. ``progress`` is a tqdm-like factory for the progress
        bars; ``after_round`` receives each completed round's history entry.
        """
        log = log or (lambda tag, value, step: None)
        d = self.s.dagger
        rounds: Any = range(self.completed_rounds, d.rounds)
        if progress is not None:
            rounds = progress(rounds, desc="DAgger rounds", initial=self.completed_rounds, total=d.rounds)
        for r in rounds:
            self.run_round(r, log, progress, sync)
            if after_round is not None:
                after_round(self.state["history"][-1])
        return self.finish()

    def finish(self) -> int:
        """Write the final ``policy.pt`` (and, with ``dagger.refit_epochs``, ``refit.pt``:
        :meth:`refit`): the round that did best on the held-out evaluation.

        DAgger's policies do not improve monotonically once beta reaches 0 (the data fill up with
        the student's own detours), so the final policy is chosen like any trained model: on the
        validation episodes (``eval_seed`` onwards; highest success, then lowest cost). Report
        test figures on other seeds (``primer_il.evaluate`` defaults to the same seeds: pass
        ``seed=``). Without evaluation episodes it is the last round. Returns the chosen round.
        """
        chosen = final_round(self.state["history"])
        policy = checkpoint.load_policy(self._verified_checkpoint(chosen))
        checkpoint.save(self.out / "policy.pt", policy, round=chosen)
        self.state["final_round"] = chosen
        write_sealed_json(self.state_path, self.state)
        self.refit()
        return chosen

    def refit(self) -> Path | None:
        """With ``dagger.refit_epochs``, ``refit.pt``: a fresh network fitted once on every
        completed round's data (``None`` without the option).

        The network starts from the run's initial weights (``seed``) and fixes its input
        normalization on round 0's data, as the run did; it then takes ``refit_epochs`` passes
        with the run's loss, batch, schedule and augmentation, its batches drawn from the
        generator ``default_rng(seed)``. When there are validation episodes, it flies them like
        a round. Its record (rounds, epochs, losses, validation, checksum) is ``state.json``'s
        ``"refit"``; a finished fit of the same rounds and epochs is verified and kept, so a run
        killed during the fit does it again on resume, and one resumed after it does not.
        """
        d = self.s.dagger
        if not d.refit_epochs:
            return None
        path = self.out / "refit.pt"
        done = self.state.get("refit")
        if (
            done
            and (done["rounds"], done["epochs"]) == (self.completed_rounds, d.refit_epochs)
            and path.exists()
        ):
            checkpoint.verify(path, done["checkpoint_sha256"])
            return path
        first = labeled_tensors(self.store.read(next(e for e in self.store.entries() if e["round"] == 0)))
        data = labeled_tensors(self.store.load())
        torch.manual_seed(self.s.seed)
        policy = StudentPolicy(self.s.policy).to(self.device)
        _fit_normalization(policy, first)
        optimizer = self._optimizer(policy)
        rng = np.random.default_rng(self.s.seed)
        losses = fit(
            policy, optimizer, data, d.refit_epochs, d.batch_size, d.alpha, rng, None, d.mirror_prob, d.lr_at,
            d.pos_weight,
        )  # fmt: skip
        summary = self._validation(policy)
        digest = checkpoint.save(path, policy, round=self.completed_rounds - 1, refit_epochs=d.refit_epochs)
        self.state["refit"] = {"rounds": self.completed_rounds, "epochs": d.refit_epochs,
                               "samples": len(data["own"]), **losses,
                               **{f"eval_{k}": v for k, v in summary.items()},
                               "checkpoint_sha256": digest}  # fmt: skip
        write_sealed_json(self.state_path, self.state)
        return path

    def _optimizer(self, policy: StudentPolicy) -> torch.optim.Optimizer:
        d = self.s.dagger
        return torch.optim.Adam(policy.parameters(), lr=d.lr, weight_decay=d.weight_decay)

    def _validation(
        self, policy: StudentPolicy | None = None, on_episode: Callable[[], None] | None = None
    ) -> dict[str, float]:
        """The summary of the validation episodes flown by ``policy`` (default: the run's own),
        empty without any; ``on_episode()`` after each (a progress bar)."""
        d = self.s.dagger
        if not d.eval_episodes:
            return {}
        each = None if on_episode is None else lambda seed, metrics, env: on_episode()
        env = dataclasses.asdict(self.s.eval_env)
        return summarize(fly(self._student(policy), env, d.eval_seeds(), on_episode=each))

    def _student(self, policy: StudentPolicy | None = None) -> StudentPlanner:
        """The student as it flies in this run's rollouts and validation: alone (no companions)
        and with the plain selection (no clearance), as the shipped networks were trained."""
        d = self.s.dagger
        return StudentPlanner(
            policy or self.policy,
            self.s.expert,
            shrink=d.shrink,
            refine=d.refine,
            clearance=0.0,
            overrides=self.s.expert_overrides,
        )

    def run_round(
        self, r: int, log: Logger, progress: Any = None, sync: Callable[[], None] | None = None
    ) -> None:
        d = self.s.dagger
        # Two streams: a round whose shard survived a kill skips the rollouts, and its retraining
        # must still draw the same batches.
        rng, train_rng = np.random.default_rng([self.s.seed, r]), np.random.default_rng([self.s.seed, r, 1])
        beta = d.beta(r)
        scalars = {"dagger/beta": beta}  # the round's figures, logged once it is recorded complete
        started = time.perf_counter()
        if r not in self.store.rounds():
            student = self._student() if beta < 1.0 else None
            seeds = d.training_seeds(self.s.seed, r)
            variants = [dataclasses.asdict(e) for e in self.s.env_mix or (self.s.env,)]
            with _Bar(progress, len(seeds), f"round {r} rollouts", "ep") as bar:
                labels = [0]

                def count(n: int) -> None:
                    labels[0] += n
                    rate = labels[0] / max(time.perf_counter() - started, 1e-9)
                    bar.postfix(f"{labels[0]} labels, {rate:.1f} labels/s")

                arrays, stats = collect(
                    variants, seeds, self.executor, student, beta, rng, self.s.expert.num_trajs,
                    d.parallel_envs, on_step=count, on_episode=bar.update,
                )  # fmt: skip
            # Kept with the shard: a round whose shard survives a kill is not collected again.
            self.store.write(r, arrays, stats={
                "expert/solve_time_ms": 1e3 * float(np.median(stats.solve_times)),
                "expert/failure_rate": stats.failure_rate,
                "dagger/labels": stats.labels,
                "dagger/student_share": stats.student_decisions / max(1, stats.labels),
                "rollout/success_rate": float(np.mean([e["success"] for e in stats.episodes])),
            })  # fmt: skip
        scalars.update(next(e for e in self.store.entries() if e["round"] == r).get("stats", {}))
        collected = time.perf_counter()
        shard_samples = sum(e["samples"] for e in self.store.entries() if e["round"] <= r)
        data = labeled_tensors(self.store.load())
        scalars["dagger/dataset_size"] = len(data["own"])
        if r == 0:  # input statistics from the expert's own flights, then fixed for the run
            _fit_normalization(self.policy, data)

        steps = d.epochs * -(-len(data["own"]) // d.batch_size)
        with _Bar(progress, steps, f"round {r} training", "batch") as bar:

            def log_batch(values: dict[str, float]) -> None:
                self.state["step"] += 1
                for key, val in values.items():
                    log(f"train/{key}", val, self.state["step"])
                bar.update()

            losses = fit(
                self.policy, self.optimizer, data, d.epochs, d.batch_size, d.alpha, train_rng, log_batch,
                d.mirror_prob, d.lr_at, d.pos_weight,
            )  # fmt: skip
        trained = time.perf_counter()
        with _Bar(progress, d.eval_episodes, f"round {r} validation", "ep") as bar:
            summary = self._validation(on_episode=bar.update)
        if d.eval_episodes:
            for key, tag in (("success", "success_rate"), ("fov_rate", "fov_rate"),
                             ("travel_time", "travel_time"), ("compute_time_median_ms", "compute_time_ms"),
                             ("cost", "cost")):  # fmt: skip
                scalars[f"eval/{tag}"] = summary[key]
        evaluated = time.perf_counter()
        for tag, seconds in (("collect", collected - started), ("train", trained - collected),
                             ("eval", evaluated - trained)):  # fmt: skip
            scalars[f"time/{tag}_s"] = seconds
        digest = checkpoint.save(
            rundir.checkpoint_path(self.out, r), self.policy,
            optimizer=self.optimizer.state_dict(), round=r, step=self.state["step"],
        )  # fmt: skip
        if sync is not None:
            sync()
        kill_point("state_write")
        self.state["completed_rounds"] = r + 1
        self.state["history"].append({"round": r, "beta": beta, "samples": len(data["own"]),
                                      "shard_samples": shard_samples, **losses,
                                      **{f"eval_{k}": v for k, v in summary.items()},
                                      "checkpoint_sha256": digest, "scalars": scalars})  # fmt: skip
        write_sealed_json(self.state_path, self.state)
        for tag, value in scalars.items():
            log(tag, value, r)


class _Bar:
    """A progress bar from a tqdm-like factory (``None``: no bar), closed on leaving the block."""

    def __init__(self, progress: Any, total: int, desc: str, unit: str) -> None:
        made = progress and total
        self._bar = progress(total=total, desc=desc, unit=f" {unit}", leave=False) if made else None

    def update(self) -> None:
        if self._bar is not None:
            self._bar.update()

    def postfix(self, text: str) -> None:
        if self._bar is not None:
            self._bar.set_postfix_str(text)  # redrawn: a long episode still shows its labels coming

    def __enter__(self) -> _Bar:
        return self

    def __exit__(self, *exc: object) -> None:
        if self._bar is not None:
            self._bar.close()


def _fit_normalization(policy: StudentPolicy, data: dict[str, torch.Tensor]) -> None:
    """Fix ``policy``'s input statistics on ``data`` (labelled tensors): own state and slots."""
    slots = torch.cat([data["obstacles"], data["agents"]], dim=1)
    masks = torch.cat([data["obstacles_mask"], data["agents_mask"]], dim=1)
    policy.fit_normalization(data["own"], slots, masks)


def final_round(history: list[dict]) -> int:
    """The round whose evaluation had the highest success rate (then the lowest cost)."""
    if not history:
        raise ValueError("no completed round")
    if "eval_success" not in history[-1]:
        return int(history[-1]["round"])
    best = max(history, key=lambda h: (h["eval_success"], -h["eval_cost"], h["round"]))
    return int(best["round"])
