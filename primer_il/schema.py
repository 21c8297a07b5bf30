"""Hydra/OmegaConf schemas derived from the frozen settings dataclasses of the other packages.

``EnvConfig`` and ``ExpertConfig`` are frozen (a running env's settings must not change), but a
structured config node has to accept command-line overrides. :func:`mutable_schema` makes a
plain dataclass with the same fields, types and defaults, so OmegaConf rejects unknown keys and
ill-typed values at compose time; :func:`build` then turns the composed node back into the frozen
class, whose ``__post_init__`` checks the values and names the field that is wrong.
"""

from __future__ import annotations

import dataclasses
import functools
import types
import typing
from typing import Any, Optional

from omegaconf import DictConfig, OmegaConf


@functools.cache
def mutable_schema(cls: type) -> type:
    """A non-frozen dataclass mirroring the dataclass ``cls`` (nested dataclasses mirrored too)."""
    hints = typing.get_type_hints(cls)
    specs = []
    for f in dataclasses.fields(cls):
        kind = _plain_type(hints[f.name])
        if dataclasses.is_dataclass(kind):
            nested = mutable_schema(kind)
            default = _default(f)
            specs.append((f.name, nested, dataclasses.field(default_factory=_factory(nested, default))))
            continue
        if f.default is not dataclasses.MISSING:
            specs.append((f.name, kind, dataclasses.field(default=f.default)))
        else:
            specs.append((f.name, kind, dataclasses.field(default_factory=f.default_factory)))
    return dataclasses.make_dataclass(f"{cls.__name__}Schema", specs)


@functools.cache
def overrides_schema(cls: type) -> type:
    """A dataclass with the flat dataclass ``cls``'s fields, each optional and ``None`` by default:
    the settings a command line may replace, leaving the others as they are (see :func:`given`)."""
    hints = typing.get_type_hints(cls)
    optional = {f.name: Optional[hints[f.name]] for f in dataclasses.fields(cls)}  # noqa: UP045
    specs = [(name, kind, dataclasses.field(default=None)) for name, kind in optional.items()]
    return dataclasses.make_dataclass(f"{cls.__name__}Overrides", specs)


def given(overrides: Any) -> dict[str, Any]:
    """The fields of an :func:`overrides_schema` instance that were set."""
    return {k: v for k, v in dataclasses.asdict(overrides).items() if v is not None}


def _plain_type(hint: Any) -> Any:
    """``X | None`` as ``Optional[X]`` (the spelling OmegaConf understands)."""
    args = typing.get_args(hint)
    if isinstance(hint, types.UnionType) or typing.get_origin(hint) is typing.Union:
        inner = [a for a in args if a is not type(None)]
        if len(inner) == 1 and len(args) == 2:
            return Optional[inner[0]]  # noqa: UP045 (OmegaConf needs typing.Optional)
    return hint


def _default(f: dataclasses.Field) -> Any:
    return f.default if f.default is not dataclasses.MISSING else f.default_factory()


def _factory(schema: type, default: Any) -> Any:
    values = dataclasses.asdict(default)
    return lambda: schema(**values)


def build(cls: type, node: DictConfig | dict, group: str) -> Any:
    """Instantiate the frozen ``cls`` from a composed node; a bad value raises ``ValueError``
    prefixed with ``group`` (``"env: sim_dt must be > 0, got -1"``)."""
    data = OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else dict(node)
    try:
        return _construct(cls, data)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{group}: {exc}") from None


def _construct(cls: type, data: dict) -> Any:
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for key, value in data.items():
        kind = _plain_type(hints.get(key))
        kwargs[key] = _construct(kind, value) if dataclasses.is_dataclass(kind) else value
    return cls(**kwargs)
