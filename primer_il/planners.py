"""The named planners, built from one typed config: ``primer`` (the shipped student), ``parm``, ``parm_star``.

    build_planner("primer")                       # the policy, its companion, the shared selection
    build_planner("parm_star", num_trajs=6)       # PARM* from configs/expert/parm_star.yaml
    build_planner(PlannerConfig(name="primer", clearance=0.0, companions=[]))

:class:`PlannerConfig` is also the schema of the ``planner`` config group of the CLIs
(``python -m primer_il.evaluate planner=parm_star planner.num_trajs=6``). The student's options
(the repairs, the mirror, the companions, the precision) are refused with an expert, which has no
candidates to repair; the cost options (``weights``, ``prediction_margin``, ``elliptic_fov``) go to the
expert's objective or to the student's selection.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

from omegaconf import OmegaConf

from experts.config import ExpertConfig
from primer_env.config import EnvConfig
from primer_env.core.cost import CostWeights
from primer_il.evaluation import Planner
from primer_il.inference import DEFAULT_PRECISION
from primer_il.paths import config_dir
from primer_il.schema import given, overrides_schema

PLANNERS = ("primer", "parm", "parm_star")
#: Cost weights that replace the planner's own (``None`` keeps them): ``planner.weights.time=4``.
WeightOverrides = overrides_schema(CostWeights)


@dataclass
class PlannerConfig:
    """Which planner flies, and how.

    Args:
        name: ``primer`` (the student), ``parm`` or ``parm_star`` (the experts of ``configs/expert/``).
        num_trajs: an expert's solutions per replan (default 1); for the student, only its
            checkpoint's K is accepted.
        checkpoint: the student's policy (default: the shipped one).
        precision: the student's MLP, ``int8`` (default) or ``fp32``.
        smoothing: the smoothing repair's weight (``None``: :data:`primer_il.planner.SMOOTHING`).
        keep_when_infeasible: keep the committed plan when no candidate is feasible.
        retime / snap_to_goal / shrink: the selection's repairs (docs/design.md#the-selection).
        mirror: also the reflected observation's candidates (``None``: the planner's default).
        refine: the local search around the pick (``None``: off, the planner's default).
        clearance: room (m) preferred around the obstacles (``None``: the planner's default).
        companions: further students' checkpoints (``None``: the shipped companion; ``[]``: none).
        weights: cost weights replacing the planner's (the expert's objective, or the selection's).
        prediction_margin: the obstacles' extra inflation (m) for prediction error.
        elliptic_fov: measure the FOV term in the frustum's elliptic cone (``None``: the planner's own).
        device: where the student's networks run: ``cpu`` (default), ``cuda`` or ``auto``
            (fp32 only on a GPU; :class:`~primer_il.inference.InferencePolicy`).
        solve_processes: the processes an expert solves its guesses in (``None``: its config's;
            ``ExpertConfig.solve_processes``).
    """

    name: str = "primer"
    num_trajs: int | None = None
    checkpoint: str | None = None
    precision: str = DEFAULT_PRECISION
    smoothing: float | None = None
    keep_when_infeasible: bool = True
    retime: bool = True
    snap_to_goal: bool = True
    shrink: bool = False
    mirror: bool | None = None
    refine: bool | None = None
    clearance: float | None = None
    companions: list[str] | None = None
    weights: WeightOverrides = field(default_factory=WeightOverrides)
    prediction_margin: float | None = None
    elliptic_fov: bool | None = None
    device: str = "cpu"
    solve_processes: int | None = None


def build_planner(
    config: PlannerConfig | str = "primer", env: EnvConfig | None = None, **fields: object
) -> Planner:
    """The planner ``config`` names (a :class:`PlannerConfig`, or a name), with ``fields`` replacing
    its fields, planning for ``env``'s drone (its camera, limits and size; default: the drone's
    defaults, :mod:`primer_env.core.vehicle`); raises ``ValueError`` naming a bad field,
    ``FileNotFoundError`` for a missing checkpoint."""
    cfg = PlannerConfig(name=config) if isinstance(config, str) else config
    if isinstance(fields.get("weights"), dict):
        fields["weights"] = WeightOverrides(**fields["weights"])
    cfg = dataclasses.replace(cfg, **fields)
    if cfg.name not in PLANNERS:
        raise ValueError(f"planner must be one of {PLANNERS}, got {cfg.name!r}")
    env = env or EnvConfig()
    return _student(cfg, env) if cfg.name == "primer" else _expert(cfg, env)


def expert_config(config: PlannerConfig | str) -> ExpertConfig:
    """The expert ``parm`` or ``parm_star`` as :func:`build_planner` flies it: its file in
    ``configs/expert/``, ``num_trajs`` solutions per replan (default 1), and the config's
    ``weights``, ``prediction_margin`` and ``elliptic_fov`` where given."""
    cfg = PlannerConfig(name=config) if isinstance(config, str) else config
    if cfg.name not in ("parm", "parm_star"):
        raise ValueError(f"expert must be 'parm' or 'parm_star', got {cfg.name!r}")
    data = OmegaConf.to_container(OmegaConf.load(config_dir() / "expert" / f"{cfg.name}.yaml"))
    data["weights"] = {**data.get("weights", {}), **given(cfg.weights)}
    data.update(_cost_options(cfg))
    if cfg.solve_processes is not None:
        data["solve_processes"] = cfg.solve_processes
    return ExpertConfig.from_dict({**data, "num_trajs": 1 if cfg.num_trajs is None else cfg.num_trajs})


def _cost_options(cfg: PlannerConfig) -> dict[str, float]:
    """The ``ExpertConfig`` fields ``cfg`` gives (``None``: keep the planner's own)."""
    options = {"prediction_margin": cfg.prediction_margin, "elliptic_fov": cfg.elliptic_fov}
    return {name: value for name, value in options.items() if value is not None}


def _student(cfg: PlannerConfig, env: EnvConfig) -> Planner:
    from primer_il.checkpoint import load_policy
    from primer_il.planner import CLEARANCE, COMPANIONS, MIRROR, REFINE, SMOOTHING, StudentPlanner

    if cfg.solve_processes is not None:
        raise ValueError(
            f"solve_processes={cfg.solve_processes!r} set for planner primer: it is an option of the "
            "experts (planner=parm or parm_star); leave it unset for the student"
        )
    weights, options = given(cfg.weights), _cost_options(cfg)
    selection = None
    if weights or options:
        selection = ExpertConfig(weights=dataclasses.replace(CostWeights(), **weights), **options).for_env(
            env
        )
    policy = load_policy(cfg.checkpoint)
    k = policy.config.num_candidates
    if cfg.num_trajs is not None and cfg.num_trajs != k:
        raise ValueError(
            f"num_trajs={cfg.num_trajs!r} for planner primer: the student proposes its checkpoint's "
            f"K={k} candidates; leave num_trajs unset or give {k}"
        )
    companions = COMPANIONS if cfg.companions is None else cfg.companions
    return StudentPlanner(
        policy,
        selection,
        precision=cfg.precision,
        smoothing=SMOOTHING if cfg.smoothing is None else cfg.smoothing,
        keep_when_infeasible=cfg.keep_when_infeasible,
        retime=cfg.retime,
        snap_to_goal=cfg.snap_to_goal,
        shrink=cfg.shrink,
        mirror=MIRROR if cfg.mirror is None else cfg.mirror,
        refine=REFINE if cfg.refine is None else cfg.refine,
        clearance=CLEARANCE if cfg.clearance is None else cfg.clearance,
        companions=[load_policy(Path(path)) for path in companions],
        device=cfg.device,
    )


def _expert(cfg: PlannerConfig, env: EnvConfig) -> Planner:
    from experts.expert import Expert
    from experts.planner import ExpertPlanner

    student_only = {
        f.name
        for f in dataclasses.fields(PlannerConfig)
        if f.name
        not in ("name", "num_trajs", "weights", "prediction_margin", "elliptic_fov", "solve_processes")
    }
    default = PlannerConfig(name=cfg.name)
    changed = sorted(name for name in student_only if getattr(cfg, name) != getattr(default, name))
    if changed:
        raise ValueError(
            f"{', '.join(changed)} set for planner {cfg.name}: these are options of the student "
            "(planner=primer); leave them unset for an expert"
        )
    return ExpertPlanner(Expert(expert_config(cfg).for_env(env)))
