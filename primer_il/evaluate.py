"""Fly seeded episodes with the student (or an expert) and print the metrics.

    python -m primer_il.evaluate checkpoint=runs/.../policy.pt scenario=single_trefoil episodes=20
    python -m primer_il.evaluate planner=parm_star scenario=position_exchange num_drones=3
    python -m primer_il.evaluate checkpoint=PATH env.latency_mode=measured output=results.json

``planner`` is ``primer`` (the student in ``checkpoint``, by default the shipped policy
:data:`primer_il.checkpoint.PRETRAINED`), ``parm`` or ``parm_star`` (the experts of
``configs/expert/``, with ``num_trajs`` solutions per replan); ``smoothing=0`` turns off the
student's smoothing repair (:mod:`experts.smoothing`), ``retime=false`` and ``snap_to_goal=false``
its other two (:mod:`experts.selection`) and ``shrink=true`` adds a third, ``mirror=false`` drops
the candidates proposed for the reflected observation (:mod:`primer_il.inference`),
``refine=true`` adds a local search around the pick (:mod:`experts.refinement`, off by default),
``clearance=0.1`` makes the pick keep 0.1 m of room from the predicted obstacles where a candidate
can (:class:`experts.selection.Repairs`; default :data:`primer_il.planner.CLEARANCE`),
``companions=[PATH,...]`` adds further students' candidates to the pool the selection picks from
(default :data:`primer_il.planner.COMPANIONS`; ``companions=[]``: the one network),
``keep_when_infeasible=false`` flies the best candidate even when it is not feasible (these are
the student's; with an expert they are refused).
``weights.<term>=...`` (``jerk``, ``yaw``, ``fov``, ``final``, ``time``) replaces that cost weight
in the planner: an expert's objective, or the student's selection score (use the weights it was
trained with). ``prediction_margin=...`` (m) replaces the planner's extra inflation of the obstacles'
boxes (:class:`experts.config.ExpertConfig`), the expert's or the student's selection's; ``0``
plans on the tracks' predictions as they are. ``fov_y_deg=47`` measures the FOV term in the
elliptic cone of the camera's frustum (unset: the planner's own, the circular cone), the expert's
or the student's selection's (use what it was trained with). The reported ``cost`` keeps the
default weights and the circular cone (:class:`primer_env.core.cost.CostWeights`), so figures stay
comparable across planners. Seeds are
``seed .. seed+episodes-1`` (the default ``seed`` is the training runs' first held-out seed).
``scenario``, ``num_drones`` and ``num_obstacles`` set those env fields; any other env field is
``env.<field>=...``.
"""

from __future__ import annotations

import dataclasses
import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import torch
from omegaconf import OmegaConf

from experts.config import ExpertConfig
from primer_env.config import EnvConfig
from primer_env.core.cost import CostWeights
from primer_il import jsonfile
from primer_il.evaluation import SUMMARY_KEYS, Planner, fly, summarize
from primer_il.inference import DEFAULT_PRECISION
from primer_il.overrides import ConfigError, compose_checked
from primer_il.schema import build, given, mutable_schema, overrides_schema

CONFIG_DIR = str(Path(__file__).resolve().parent.parent / "configs")
PLANNERS = ("primer", "parm", "parm_star")
EnvSchema = mutable_schema(EnvConfig)


#: Cost weights that replace the planner's own (``None`` keeps them): ``weights.time=4``.
WeightOverrides = overrides_schema(CostWeights)


@dataclass
class EvaluateConfig:
    checkpoint: str | None = None
    planner: str = "primer"
    precision: str = DEFAULT_PRECISION
    smoothing: float | None = None  # primer: the smoothing repair's weight (None: the planner's default)
    keep_when_infeasible: bool = True  # primer: keep the committed plan when no candidate is feasible
    retime: bool = True  # primer: also offer each candidate retimed to its limits
    snap_to_goal: bool = True  # primer: move the candidates' end points onto the goal
    shrink: bool = False  # primer: fly copies that need more than T_MAX in T_MAX, shrunk
    mirror: bool | None = None  # primer: the reflected observation's candidates too (None: MIRROR)
    refine: bool | None = None  # primer: the local search around the pick (None: REFINE)
    clearance: float | None = None  # primer: room preferred around the obstacles, m (None: CLEARANCE)
    companions: list[str] | None = None  # primer: further students' checkpoints (None: COMPANIONS)
    num_trajs: int | None = None  # experts: solutions per replan (default 1); primer: its K only
    scenario: str = "single_trefoil"
    num_drones: int | None = None
    num_obstacles: int | None = None
    env: EnvSchema = field(default_factory=EnvSchema)
    weights: WeightOverrides = field(default_factory=WeightOverrides)
    prediction_margin: float | None = None  # the planner's obstacle inflation for prediction error (m)
    fov_y_deg: float | None = None  # the FOV term's elliptic cone (None: the planner's own, circular)
    episodes: int = 20
    seed: int = 1_000_000_000
    torch_threads: int = 1
    output: str | None = None


def make_planner(cfg: EvaluateConfig) -> Planner:
    """The planner named by ``cfg.planner``; raises ``ValueError``/``FileNotFoundError``."""
    return build_planner(
        cfg.planner,
        cfg.num_trajs,
        cfg.checkpoint,
        cfg.precision,
        cfg.smoothing,
        cfg.keep_when_infeasible,
        cfg.retime,
        cfg.snap_to_goal,
        cfg.shrink,
        given(cfg.weights),
        cfg.mirror,
        cfg.prediction_margin,
        cfg.refine,
        cfg.fov_y_deg,
        cfg.clearance,
        cfg.companions,
    )


def build_planner(
    name: str,
    num_trajs: int | None = None,
    checkpoint: str | None = None,
    precision: str = DEFAULT_PRECISION,
    smoothing: float | None = None,
    keep_when_infeasible: bool = True,
    retime: bool = True,
    snap_to_goal: bool = True,
    shrink: bool = False,
    weights: dict[str, float] | None = None,
    mirror: bool | None = None,
    prediction_margin: float | None = None,
    refine: bool | None = None,
    fov_y_deg: float | None = None,
    clearance: float | None = None,
    companions: Sequence[str | os.PathLike] | None = None,
) -> Planner:
    """``primer`` (the student in ``checkpoint``, default the shipped policy; ``smoothing`` and
    ``mirror`` default to :data:`primer_il.planner.SMOOTHING` and :data:`~primer_il.planner.MIRROR`,
    ``refine`` to :data:`~primer_il.planner.REFINE`, ``clearance`` to
    :data:`~primer_il.planner.CLEARANCE`, ``companions`` (checkpoint paths) to
    :data:`~primer_il.planner.COMPANIONS`; ``keep_when_infeasible``, ``retime``, ``snap_to_goal``,
    ``shrink``, ``mirror``, ``refine``, ``clearance`` and ``companions`` as in
    :class:`~primer_il.planner.StudentPlanner`) or an expert (``parm`` / ``parm_star`` from
    ``configs/expert/`` with ``num_trajs`` solutions per replan, default 1). The student proposes
    its checkpoint's K candidates (twice that with the mirror), and each companion its own:
    ``num_trajs``, if given, must be the checkpoint's K. ``weights`` replaces some of the cost
    weights, ``prediction_margin`` the obstacles' extra inflation and ``fov_y_deg`` (if given)
    the FOV term's cone
    (:class:`~experts.config.ExpertConfig`): the expert's, or those of the student's selection."""
    if name not in PLANNERS:
        raise ValueError(f"planner must be one of {PLANNERS}, got {name!r}")
    weights = weights or {}
    if name == "primer":
        from primer_il.checkpoint import load_policy
        from primer_il.planner import CLEARANCE, COMPANIONS, MIRROR, REFINE, SMOOTHING, StudentPlanner

        smoothing = SMOOTHING if smoothing is None else smoothing
        mirror = MIRROR if mirror is None else mirror
        refine = REFINE if refine is None else refine
        clearance = CLEARANCE if clearance is None else clearance
        companions = COMPANIONS if companions is None else companions
        selection = None
        given = _given(prediction_margin=prediction_margin, fov_y_deg=fov_y_deg)
        if weights or given:
            selection = ExpertConfig(weights=dataclasses.replace(CostWeights(), **weights), **given)
        policy = load_policy(checkpoint)
        k = policy.config.num_candidates
        if num_trajs is not None and num_trajs != k:
            raise ValueError(
                f"num_trajs={num_trajs!r} for planner primer: the student proposes its checkpoint's "
                f"K={k} candidates; leave num_trajs unset or give {k}"
            )
        return StudentPlanner(
            policy,
            selection,
            precision=precision,
            smoothing=smoothing,
            keep_when_infeasible=keep_when_infeasible,
            retime=retime,
            snap_to_goal=snap_to_goal,
            shrink=shrink,
            mirror=mirror,
            refine=refine,
            clearance=clearance,
            companions=[load_policy(path) for path in companions],
        )
    # An expert has no candidates to repair: a selection option given with it would do nothing.
    changed = {
        "smoothing": smoothing is not None,
        "mirror": mirror is not None,
        "refine": refine is not None,
        "clearance": clearance is not None,
        "companions": companions is not None,
        "keep_when_infeasible": not keep_when_infeasible,
        "retime": not retime,
        "snap_to_goal": not snap_to_goal,
        "shrink": shrink,
    }
    given_to_expert = [k for k, v in changed.items() if v]
    if given_to_expert:
        raise ValueError(
            f"{', '.join(given_to_expert)} set for planner {name}: these are options of the student's "
            "selection (planner=primer); leave them unset for an expert"
        )
    from experts.expert import Expert
    from experts.planner import ExpertPlanner

    return ExpertPlanner(Expert(expert_config(name, num_trajs, weights, prediction_margin, fov_y_deg)))


def expert_config(
    name: str,
    num_trajs: int | None = None,
    weights: dict[str, float] | None = None,
    prediction_margin: float | None = None,
    fov_y_deg: float | None = None,
) -> ExpertConfig:
    """The expert ``parm`` or ``parm_star`` as :func:`build_planner` flies it: its file in
    ``configs/expert/``, ``num_trajs`` solutions per replan (default 1), ``weights`` and
    ``prediction_margin`` and ``fov_y_deg`` (where given) replacing the file's."""
    if name not in ("parm", "parm_star"):
        raise ValueError(f"expert must be 'parm' or 'parm_star', got {name!r}")
    data = OmegaConf.to_container(OmegaConf.load(Path(CONFIG_DIR) / "expert" / f"{name}.yaml"))
    data["weights"] = {**data.get("weights", {}), **(weights or {})}
    data.update(_given(prediction_margin=prediction_margin, fov_y_deg=fov_y_deg))
    trajs = 1 if num_trajs is None else num_trajs
    return ExpertConfig.from_dict({**data, "num_trajs": trajs})


def _given(**fields: float | None) -> dict[str, float]:
    """The ``ExpertConfig`` fields that were given (``None``: keep the planner's own)."""
    return {name: value for name, value in fields.items() if value is not None}


#: Environment fields that are top-level settings here (``scenario=...``, not ``env.scenario=...``).
_TOP_LEVEL = ("scenario", "num_drones", "num_obstacles")


def _refuse_misplaced(names: list[str]) -> None:
    """The top-level fields overwrite the env group's, so giving them there would be ignored."""
    if names:
        raise ValueError(
            f"give {', '.join(f'{k}=...' for k in names)} at the top level, not as "
            f"{', '.join(f'env.{k}' for k in names)}"
        )


def run(cfg: EvaluateConfig) -> tuple[list[dict[str, float]], dict[str, float]]:
    if not isinstance(cfg.episodes, int) or cfg.episodes < 1:
        raise ValueError(f"episodes must be an integer >= 1, got {cfg.episodes!r}")
    if (
        not isinstance(cfg.seed, int)
        or isinstance(cfg.seed, bool)
        or not 0 <= cfg.seed <= 2**32 - cfg.episodes
    ):
        raise ValueError(f"seed must be an integer in [0, 2**32 - episodes], got {cfg.seed!r}")
    if not isinstance(cfg.torch_threads, int) or cfg.torch_threads < 1:
        raise ValueError(f"torch_threads must be an integer >= 1, got {cfg.torch_threads!r}")
    env = cfg.env if isinstance(cfg.env, dict) else dataclasses.asdict(cfg.env)
    defaults = EnvConfig()
    _refuse_misplaced([k for k in _TOP_LEVEL if k in env and env[k] != getattr(defaults, k)])
    env_fields = {
        **env,
        "scenario": cfg.scenario,
        "num_drones": cfg.num_drones,
        "num_obstacles": cfg.num_obstacles,
    }
    env_cfg = build(EnvConfig, env_fields, "env")
    planner = make_planner(cfg)
    torch.set_num_threads(cfg.torch_threads)
    results = fly(planner, dataclasses.asdict(env_cfg), range(cfg.seed, cfg.seed + cfg.episodes))
    return results, summarize(results)


def config_from_args(args: list[str]) -> EvaluateConfig:
    """The validated settings of ``python -m primer_il.evaluate ARGS`` (raises ``ConfigError`` or
    ``ValueError`` naming a bad key or value)."""
    _refuse_misplaced([k for k in _TOP_LEVEL if any(a.lstrip("+~").startswith(f"env.{k}=") for a in args)])
    node = compose_checked(args, CONFIG_DIR, "evaluate", EvaluateConfig)
    return EvaluateConfig(
        **{k: node[k] for k in node if k not in ("env", "weights")},
        env=OmegaConf.to_container(node.env),
        weights=WeightOverrides(**OmegaConf.to_container(node.weights)),
    )


def main(argv: list[str] | None = None) -> None:
    args = sys.argv[1:] if argv is None else argv
    try:
        cfg = config_from_args(args)
        results, summary = run(cfg)
    except (ConfigError, ValueError, FileNotFoundError) as exc:
        print(f"primer_il.evaluate: error: {exc}", file=sys.stderr)
        sys.exit(2)
    what = cfg.planner if cfg.planner != "primer" else f"primer ({cfg.checkpoint or 'shipped policy'})"
    print(f"planner={what} scenario={cfg.scenario} episodes={cfg.episodes} seeds={cfg.seed}..")
    print("| seed | " + " | ".join(SUMMARY_KEYS) + " |")
    print("|---" * (len(SUMMARY_KEYS) + 1) + "|")
    for res in results:
        print(f"| {int(res['seed'])} | " + " | ".join(f"{res[k]:.3g}" for k in SUMMARY_KEYS) + " |")
    print("| summary | " + " | ".join(f"{summary[k]:.3g}" for k in SUMMARY_KEYS) + " |")
    print(
        f"summary: means over the {cfg.episodes} episodes, except travel_time (over the "
        f"{int(summary['arrived'])} in which every drone arrived) and compute_time_median_ms (the "
        "median of the episodes' medians)"
    )
    if cfg.output:
        Path(cfg.output).write_text(jsonfile.dumps({"summary": summary, "episodes": results}))
        print(f"wrote {cfg.output}")


if __name__ == "__main__":
    main()
