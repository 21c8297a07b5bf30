"""Configuration of ``python -m primer_il.benchmark``: the Hydra schema and its validated form.

``configs/benchmark/benchmark.yaml`` picks a suite from ``configs/benchmark/suite/``. Each suite
file sets the fields of :class:`SuiteSchema` it uses and, under ``quick:``, the values that
replace them when ``quick=true``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from primer_env.config import EnvConfig
from primer_il.inference import DEFAULT_PRECISION, PRECISIONS
from primer_il.paths import results_dir
from primer_il.planners import PlannerConfig

#: Episodes per cell of a full run, where the suite file sets none (the issue asks for at least 20).
DEFAULT_SEEDS = 20
PLANNER_LABELS = {"primer": "PRIMER", "parm": "PARM", "parm_star": "PARM*"}


@dataclass(frozen=True)
class PlannerSpec:
    """A planner of a table: ``name`` (``primer``, ``parm``, ``parm_star``), trajectories per replan."""

    name: str
    trajs: int

    def __post_init__(self) -> None:
        if self.name not in PLANNER_LABELS:
            raise ValueError(
                f"suite.planners: name must be one of {sorted(PLANNER_LABELS)}, got {self.name!r}"
            )
        if not isinstance(self.trajs, int) or not 1 <= self.trajs <= 6:
            raise ValueError(f"suite.planners: trajs must be an integer in [1, 6], got {self.trajs!r}")

    @property
    def label(self) -> str:
        return PLANNER_LABELS[self.name]


@dataclass
class SuiteSchema:
    """Fields of the suite files (each suite reads the ones it needs). ``seeds``: episodes per
    cell of a full run (``None``: :data:`DEFAULT_SEEDS`); ``quick.seeds`` replaces it in a quick
    run, and the command's ``seeds=`` in a full one. ``expert_processes``: the processes an
    expert solves its guesses in (``ExpertConfig.solve_processes``; the labels do not depend on
    it, the compute time, which measured latency flies with, does)."""

    name: str = "paper_multi"
    seeds: int | None = None
    env: dict[str, Any] = field(default_factory=dict)
    cells: list[Any] = field(default_factory=list)
    planners: list[Any] = field(default_factory=list)
    observations: int = 100
    expert_trajs: list[int] = field(default_factory=lambda: [1, 6])
    batch_drones: list[int] = field(default_factory=lambda: [1, 8, 32])
    swarm_time: float = 8.0
    drones: list[int] = field(default_factory=lambda: [1, 3, 8, 16, 32])
    obstacles: list[int] = field(default_factory=lambda: [2, 4, 8, 16])
    radius_per_drone: float = 0.25
    expert_max_drones: int = 3
    expert_processes: int = 1
    video: bool = False
    quick: dict[str, Any] = field(default_factory=dict)


@dataclass
class BenchmarkConfig:
    """The command line (``python -m primer_il.benchmark suite=... quick=true ...``).

    Args:
        suite: the suite (a file of ``configs/benchmark/suite/``).
        checkpoint: the student (default: the shipped policy).
        companions: further students whose candidates join the student's pool (checkpoint
            paths; default :data:`primer_il.planner.COMPANIONS`).
        clearance: the room (m) the student's pick keeps from the predicted obstacles where a
            candidate can (default :data:`primer_il.planner.CLEARANCE`).
        precision: the student's MLP precision, ``int8`` (the default) or ``fp32``.
        quick: fewer seeds and smaller settings (the suite's ``quick:`` block).
        seeds: episodes per cell (default: the suite file's ``seeds``, else 20; not with
            ``quick``, which uses the suite's ``quick.seeds``, default 2).
        seed: the first episode seed.
        run_dir: the output directory; an existing one is resumed (its finished episodes are kept).
        output_root: where new runs go (``<root>/<suite>/<date-time>/``).
        publish: copy the results to the checkout's ``docs/results/<suite>/`` (default: yes for a
            full run in a checkout, no for a ``quick`` one, so that a smoke run never replaces the
            published tables, and no from an installed wheel, which has no such folder).
    """

    suite: SuiteSchema = field(default_factory=SuiteSchema)
    checkpoint: str | None = None
    companions: list[str] | None = None
    clearance: float | None = None
    precision: str = DEFAULT_PRECISION
    quick: bool = False
    seeds: int | None = None
    seed: int = 3_000_000_000
    run_dir: str | None = None
    output_root: str = "runs/benchmark"
    publish: bool | None = None


@dataclass(frozen=True)
class SuiteSettings:
    """What a suite runs with, validated (built by :func:`settings`)."""

    name: str
    env: dict[str, Any]
    cells: list[dict[str, Any]]
    planners: list[PlannerSpec]
    seeds: list[int]
    seed: int
    checkpoint: str | None
    companions: tuple[str, ...] | None
    clearance: float | None
    precision: str
    observations: int
    expert_trajs: list[int]
    batch_drones: list[int]
    swarm_time: float
    drones: list[int]
    obstacles: list[int]
    radius_per_drone: float
    expert_max_drones: int
    expert_processes: int
    video: bool
    quick: bool
    publish: bool


def _is_count(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= 1


def _positive_ints(name: str, values: Any) -> list[int]:
    values = list(values)
    if not values or not all(_is_count(v) for v in values):
        raise ValueError(f"suite.{name} must be a non-empty list of integers >= 1, got {values!r}")
    return values


def settings(cfg: BenchmarkConfig | dict) -> SuiteSettings:
    """Validate the composed config; raises ``ValueError`` naming the field."""
    data = cfg if isinstance(cfg, dict) else dataclasses.asdict(cfg)
    suite = dict(data["suite"])
    quick = bool(data["quick"])
    replaced = dict(suite.pop("quick", None) or {})
    if quick and data["seeds"] is not None:
        raise ValueError(
            f"seeds={data['seeds']!r} cannot go with quick=true, which flies suite.quick.seeds per cell; "
            "drop one of them"
        )
    suite_seeds = DEFAULT_SEEDS if suite.get("seeds") is None else suite["seeds"]
    if not _is_count(suite_seeds):
        raise ValueError(f"suite.seeds must be an integer >= 1, got {suite_seeds!r}")
    full_seeds = suite_seeds if data["seeds"] is None else data["seeds"]
    if not _is_count(full_seeds):
        raise ValueError(f"seeds must be an integer >= 1, got {full_seeds!r}")
    quick_seeds = replaced.pop("seeds", 2)
    seeds = quick_seeds if quick else full_seeds
    unknown = set(replaced) - {f.name for f in dataclasses.fields(SuiteSchema)}
    if unknown:
        raise ValueError(f"suite.quick has unknown fields {sorted(unknown)}")
    if quick:
        suite.update(replaced)
    if not _is_count(seeds):
        raise ValueError(f"suite.quick.seeds must be an integer >= 1, got {seeds!r}")
    seed = data["seed"]
    if not isinstance(seed, int) or not 0 <= seed <= 2**32 - 1 - seeds:
        raise ValueError(f"seed must be an integer in [0, 2**32 - 1 - seeds], got {seed!r}")
    if data["precision"] not in PRECISIONS:
        raise ValueError(f"precision must be one of {PRECISIONS}, got {data['precision']!r}")
    if data["checkpoint"] is not None and not Path(data["checkpoint"]).is_file():
        # Checked here, not when the first PRIMER cell starts (after an hour of expert cells).
        raise ValueError(
            f"checkpoint {data['checkpoint']!r} does not exist (give checkpoint=PATH to a .pt file)"
        )
    companions = None if data["companions"] is None else tuple(str(c) for c in data["companions"])
    for path in companions or ():
        if not Path(path).is_file():
            raise ValueError(f"companions: {path!r} does not exist (give companions=[PATH,...] of .pt files)")
    clearance = data["clearance"]
    number = isinstance(clearance, int | float) and not isinstance(clearance, bool)
    if clearance is not None and not (number and 0 <= clearance < float("inf")):
        raise ValueError(f"clearance must be a finite number >= 0, got {clearance!r}")
    checkout = results_dir() is not None
    publish = not quick and checkout if data["publish"] is None else data["publish"]
    if not isinstance(publish, bool):
        raise ValueError(f"publish must be true or false, got {publish!r}")
    if publish and not checkout:
        raise ValueError(
            "publish=true copies the tables to a checkout's docs/results/, and this package runs from "
            "an installed wheel; leave publish unset (the results stay in the run directory)"
        )
    env = dict(suite["env"])
    try:
        EnvConfig.from_kwargs(**env)  # a bad env field fails here, named by EnvConfig
    except ValueError as exc:
        raise ValueError(f"suite.env: {exc}") from None
    cells = [dict(c) for c in suite["cells"]]
    for cell in cells:
        if "label" not in cell:
            raise ValueError(f"suite.cells: every cell needs a label, got {cell!r}")
        EnvConfig(**{**env, **{k: v for k, v in cell.items() if k != "label"}})
    planners = [PlannerSpec(str(p["name"]), p.get("trajs", 1)) for p in suite["planners"]]
    for name in ("radius_per_drone", "swarm_time"):
        if not float(suite[name]) > 0:
            raise ValueError(f"suite.{name} must be > 0, got {suite[name]!r}")
    if not isinstance(suite["expert_max_drones"], int) or suite["expert_max_drones"] < 0:
        raise ValueError(
            f"suite.expert_max_drones must be an integer >= 0, got {suite['expert_max_drones']!r}"
        )
    if not _is_count(suite["expert_processes"]):
        raise ValueError(f"suite.expert_processes must be an integer >= 1, got {suite['expert_processes']!r}")
    return SuiteSettings(
        name=str(suite["name"]),
        env=env,
        cells=cells,
        planners=planners,
        seeds=list(range(seed, seed + seeds)),
        seed=seed,
        checkpoint=data["checkpoint"],
        companions=companions,
        clearance=None if clearance is None else float(clearance),
        precision=data["precision"],
        observations=_positive_ints("observations", [suite["observations"]])[0],
        expert_trajs=_positive_ints("expert_trajs", suite["expert_trajs"]),
        batch_drones=_positive_ints("batch_drones", suite["batch_drones"]),
        swarm_time=float(suite["swarm_time"]),
        drones=_positive_ints("drones", suite["drones"]),
        obstacles=_positive_ints("obstacles", suite["obstacles"]),
        radius_per_drone=float(suite["radius_per_drone"]),
        expert_max_drones=suite["expert_max_drones"],
        expert_processes=suite["expert_processes"],
        video=bool(suite["video"]),
        quick=quick,
        publish=publish,
    )


def env_kwargs(base: dict[str, Any], **fields: Any) -> dict[str, Any]:
    """Validated env keyword arguments (raises ``ValueError`` naming a bad field)."""
    return dataclasses.asdict(EnvConfig(**{**base, **fields}))


def student_options(s: SuiteSettings) -> dict[str, Any]:
    """The student's companions (checkpoint paths) and clearance as the suite flies them: the
    settings' where given, else the shipped planner's (:data:`primer_il.planner.COMPANIONS`,
    :data:`~primer_il.planner.CLEARANCE`)."""
    from primer_il.planner import CLEARANCE, COMPANIONS

    return {
        "companions": list(COMPANIONS if s.companions is None else s.companions),
        "clearance": CLEARANCE if s.clearance is None else s.clearance,
    }


def student_config(s: SuiteSettings) -> PlannerConfig:
    """The student as the suite flies it (:func:`primer_il.planners.build_planner` builds it)."""
    return PlannerConfig(name="primer", checkpoint=s.checkpoint, precision=s.precision, **student_options(s))
