"""Fly seeded episodes with the student (or an expert) and print the metrics.

    python -m primer_il.evaluate                                          # the shipped planner
    python -m primer_il.evaluate planner.checkpoint=runs/.../policy.pt planner.companions=[]
    python -m primer_il.evaluate planner=parm_star env=position_exchange env.num_drones=1
    python -m primer_il.evaluate env.latency_mode=measured episodes=50 output=results.json

Two config groups, as in training: ``env`` (``configs/env/``, every field of
:class:`~primer_env.config.EnvConfig` as ``env.<field>=...``; default ``single_trefoil``) and
``planner`` (``configs/planner/``: ``primer``, ``parm``, ``parm_star``; every field of
:class:`~primer_il.planners.PlannerConfig` as ``planner.<field>=...``: the student's checkpoint,
precision, repairs, mirror, clearance and companions, an expert's ``num_trajs``, and for both
the cost ``weights``, ``prediction_margin`` and ``elliptic_fov``). The planner plans for the
env's drone: its camera, limits and size are the env's (``env.fov_x_deg=90`` changes both).
The reported ``cost`` keeps the default weights and the circular cone
(:class:`primer_env.core.cost.CostWeights`), so figures stay comparable across planners. Seeds
are ``seed .. seed+episodes-1`` (the default ``seed`` is the training runs' first held-out seed).
"""

from __future__ import annotations

import dataclasses
import sys
from dataclasses import dataclass, field
from pathlib import Path

import torch
from omegaconf import OmegaConf

from primer_env.config import EnvConfig
from primer_il import jsonfile
from primer_il.evaluation import SUMMARY_KEYS, Planner, fly, summarize
from primer_il.overrides import ConfigError, cli_flags, compose_checked
from primer_il.paths import CONFIG_DIR
from primer_il.planners import PlannerConfig, WeightOverrides, build_planner
from primer_il.schema import build, mutable_schema

EnvSchema = mutable_schema(EnvConfig)
#: The config groups of ``configs/evaluate.yaml``.
GROUPS = ("env", "planner")


@dataclass
class EvaluateConfig:
    """``python -m primer_il.evaluate``'s settings (``configs/evaluate.yaml``)."""

    env: EnvSchema = field(default_factory=EnvSchema)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    episodes: int = 20
    seed: int = 1_000_000_000
    torch_threads: int = 1
    output: str | None = None


def make_planner(cfg: EvaluateConfig, env: EnvConfig) -> Planner:
    """The planner ``cfg.planner`` names, for ``env``'s drone; raises ``ValueError``/``FileNotFoundError``."""
    return build_planner(cfg.planner, env)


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
    env_cfg = build(EnvConfig, dataclasses.asdict(cfg.env), "env")
    planner = make_planner(cfg, env_cfg)
    torch.set_num_threads(cfg.torch_threads)
    results = fly(planner, dataclasses.asdict(env_cfg), range(cfg.seed, cfg.seed + cfg.episodes))
    return results, summarize(results)


def config_from_args(args: list[str]) -> EvaluateConfig:
    """The validated settings of ``python -m primer_il.evaluate ARGS`` (raises ``ConfigError`` or
    ``ValueError`` naming a bad key or value)."""
    node = compose_checked(args, CONFIG_DIR, "evaluate", EvaluateConfig, GROUPS)
    planner = OmegaConf.to_container(node.planner)
    return EvaluateConfig(
        env=EnvSchema(**OmegaConf.to_container(node.env)),
        planner=PlannerConfig(**{**planner, "weights": WeightOverrides(**planner["weights"])}),
        **{k: node[k] for k in ("episodes", "seed", "torch_threads", "output")},
    )


def main(argv: list[str] | None = None) -> None:
    args = sys.argv[1:] if argv is None else argv
    try:
        args = cli_flags(args, "primer_il.evaluate", __doc__, CONFIG_DIR, "evaluate", EvaluateConfig, GROUPS)
        if args is None:
            return
        cfg = config_from_args(args)
        results, summary = run(cfg)
    except (ConfigError, ValueError, FileNotFoundError) as exc:
        print(f"primer_il.evaluate: error: {exc}", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt:
        print("primer_il.evaluate: interrupted; nothing was written", file=sys.stderr)
        sys.exit(130)
    p = cfg.planner
    what = p.name if p.name != "primer" else f"primer ({p.checkpoint or 'shipped policy'})"
    print(f"planner={what} scenario={cfg.env.scenario} episodes={cfg.episodes} seeds={cfg.seed}..")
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
