"""The structured schema of ``python -m primer_il.train`` (``configs/train.yaml`` and its groups).

The schema mirrors the settings dataclasses (:class:`~primer_env.config.EnvConfig`,
:class:`~experts.config.ExpertConfig`, :class:`~primer_il.policy.PolicyConfig`,
:class:`~primer_il.dagger.DaggerConfig`, :class:`~primer_il.executors.ExecutorConfig`), so Hydra
rejects an unknown key or an ill-typed value when it composes the config, and
:func:`settings_from` rejects a bad value (a negative round count, alpha < 0, K < 1) by naming
the field, before anything runs.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass, field
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import DictConfig, OmegaConf

from experts.config import PHYSICAL, ExpertConfig
from primer_env.config import EnvConfig
from primer_il.dagger import DaggerConfig, TrainSettings
from primer_il.device import resolve_device
from primer_il.executors import ExecutorConfig
from primer_il.policy import PolicyConfig
from primer_il.schema import build, mutable_schema

#: Config groups (directories of ``configs/``) and the class each one fills.
GROUPS: dict[str, type] = {
    "env": EnvConfig,
    "expert": ExpertConfig,
    "policy": PolicyConfig,
    "dagger": DaggerConfig,
    "executor": ExecutorConfig,
}


EnvSchema = mutable_schema(EnvConfig)
ExpertSchema = mutable_schema(ExpertConfig)
PolicySchema = mutable_schema(PolicyConfig)
DaggerSchema = mutable_schema(DaggerConfig)
ExecutorSchema = mutable_schema(ExecutorConfig)


@dataclass
class MixSchema:
    """Training-environment variants (``configs/mix/``): each a dict of env fields applied on
    top of ``env``; the parallel environments of a round cycle through them. Empty: ``env`` only."""

    variants: list[Any] = field(default_factory=list)


@dataclass
class TrainConfig:
    """Root of the training config; ``eval_env`` is the environment of the held-out evaluation."""

    env: EnvSchema = field(default_factory=EnvSchema)
    eval_env: EnvSchema = field(default_factory=EnvSchema)
    expert: ExpertSchema = field(default_factory=ExpertSchema)
    policy: PolicySchema = field(default_factory=PolicySchema)
    dagger: DaggerSchema = field(default_factory=DaggerSchema)
    executor: ExecutorSchema = field(default_factory=ExecutorSchema)
    mix: MixSchema = field(default_factory=MixSchema)
    seed: int = 0
    torch_threads: int = 2
    device: str = "auto"
    #: With ``resume=RUN_DIR``: make the run's shard manifest again from its shards (primer_il.rundir).
    rebuild_manifest: bool = False


def register() -> None:
    """Make ``train_schema`` available to ``configs/train.yaml``'s defaults list."""
    ConfigStore.instance().store(name="train_schema", node=TrainConfig)


def settings_from(cfg: DictConfig, overrides: Collection[str] = ()) -> tuple[TrainSettings, ExecutorConfig]:
    """Validated settings (the torch thread count among them) and executor config; raises
    ``ValueError``.

    The expert takes the env's camera, limits and drone size, except where ``overrides`` (the
    command line's) set them on purpose (``expert.fov_x_deg=60``, ``expert.limits.v=3``): those are
    kept, as explicit overrides (``TrainSettings.expert_overrides``)."""
    parts = {name: build(cls, cfg[name], name) for name, cls in GROUPS.items()}
    executor = parts.pop("executor")
    keys = {o.split("=", 1)[0].lstrip("+~") for o in overrides}
    asked = tuple(n for n in PHYSICAL if f"expert.{n}" in keys or f"expert.{n.split('.')[0]}" in keys)
    parts["expert"] = parts["expert"].for_env(parts["env"], keep=asked)
    base = OmegaConf.to_container(cfg.env)
    variants = [dict(v) for v in OmegaConf.to_container(cfg.mix.variants)]
    mix = tuple(build(EnvConfig, {**base, **v}, f"mix.variants[{i}]") for i, v in enumerate(variants))
    resolve_device(cfg.device)  # a bad setting, or cuda without a GPU, stops here
    settings = TrainSettings(
        eval_env=build(EnvConfig, cfg.eval_env, "eval_env"),
        seed=cfg.seed,
        env_mix=mix,
        device=cfg.device,
        torch_threads=cfg.torch_threads,
        expert_overrides=tuple(n for n in asked if n in parts["expert"].physical_mismatches(parts["env"])),
        **parts,
    )
    return settings, executor
