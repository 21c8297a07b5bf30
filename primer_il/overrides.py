"""Check command-line overrides against the schema before Hydra runs, for one-line errors.

Hydra would reject an unknown key or an ill-typed value too, but with a multi-line report; a
user who typed ``dagger.rouns=3`` should read one line that names the key and what is accepted.
``resume=RUN_DIR`` is expanded here into that run's own overrides plus ``hydra.run.dir=RUN_DIR``.
"""

from __future__ import annotations

from collections.abc import Collection
from pathlib import Path

from hydra import compose, initialize_config_dir
from hydra.core.config_store import ConfigStore
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.errors import ConfigCompositionException
from omegaconf import DictConfig, ListConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException


class ConfigError(ValueError):
    """A bad command-line override (the message is one line)."""


#: Overrides that ``resume=RUN_DIR`` takes besides the run's own: they change how it is opened,
#: not what it computes, and are not carried over to the next resume.
RESUME_OPTIONS = ("rebuild_manifest=",)


def resume_overrides(run_dir: str) -> list[str]:
    """The overrides a run was started with, to continue it in its own directory."""
    path = Path(run_dir)
    saved = path / ".hydra" / "overrides.yaml"
    if not saved.is_file():
        raise ConfigError(f"resume={run_dir!r} is not a training run directory (no .hydra/overrides.yaml)")
    try:
        loaded = OmegaConf.load(saved)
        if not isinstance(loaded, ListConfig) or not all(isinstance(o, str) for o in loaded):
            raise ValueError("not a list of overrides")
        overrides = [str(o) for o in loaded]
    except Exception as exc:
        why = f"{type(exc).__name__}: {(str(exc).strip().splitlines() or [''])[0]}"
        raise ConfigError(f"resume={run_dir!r}: {saved} is unreadable ({why})") from None
    kept = [o for o in overrides if not o.startswith(("hydra.run.dir=", *RESUME_OPTIONS))]
    return [*kept, f"hydra.run.dir={path}"]


def preflight(
    args: list[str], config_dir: str, schema_cls: type, groups: Collection[str] = (), resumable: bool = False
) -> list[str]:
    """Validate ``args`` (Hydra overrides and flags) against the structured ``schema_cls`` whose
    config groups (directories of ``config_dir``) are ``groups``; returns the arguments for Hydra."""
    flags, overrides = split_flags(args)
    resume = [o for o in overrides if resumable and o.startswith("resume=")]
    if resume:
        options = [o for o in overrides if o.startswith(RESUME_OPTIONS)]
        if len(overrides) > 1 + len(options):
            raise ConfigError(
                "resume=RUN_DIR takes no other overrides (the run's own are reused) but rebuild_manifest=true"
            )
        for option in options:
            if option.split("=", 1)[1] not in ("true", "false"):
                raise ConfigError(
                    f"invalid value for rebuild_manifest: {option.split('=', 1)[1]!r} (true or false)"
                )
        run_dir = resume[0].split("=", 1)[1]
        saved = resume_overrides(run_dir)
        try:  # the run's own overrides, checked like any others: the file may be damaged
            preflight(saved, config_dir, schema_cls, groups)
        except ConfigError as exc:
            bad = f"resume={run_dir}: .hydra/overrides.yaml holds a bad override"
            raise ConfigError(f"{bad}: {exc}") from None
        return [*flags, *saved, *options]
    try:
        parsed = OverridesParser.create().parse_overrides(overrides)
    except Exception as exc:
        raise ConfigError(f"cannot parse the overrides: {str(exc).splitlines()[0]}") from None
    schema = OmegaConf.structured(schema_cls)
    for ov in parsed:
        key = ov.key_or_group
        if key.startswith("hydra") or ov.is_delete():
            continue
        if key in groups and not ov.is_sweep_override() and isinstance(ov.value(), str):
            _check_option(config_dir, key, ov.value())
            continue
        _check_key(schema, key)
        if not ov.is_sweep_override():
            try:
                OmegaConf.update(schema, key, ov.value(), merge=True)
            except OmegaConfBaseException as exc:
                raise ConfigError(f"invalid value for {key}: {str(exc).splitlines()[0]}") from None
    return args


#: Hydra's flags that take a value as the next argument (``--cfg job``), and ``--info``'s topics.
_VALUED_FLAGS = {"--cfg", "-c", "--package", "-p", "--config-path", "-cp", "--config-name", "-cn",
                 "--config-dir", "-cd", "--experimental-rerun"}  # fmt: skip
_INFO_TOPICS = {"all", "config", "defaults", "defaults-tree", "plugins", "searchpath"}


def split_flags(args: list[str]) -> tuple[list[str], list[str]]:
    """``args`` as (flags with their values, overrides): ``--cfg job`` stays one flag, and so does
    ``--info`` with its optional topic."""
    flags: list[str] = []
    overrides: list[str] = []
    i = 0
    while i < len(args):
        arg = args[i]
        i += 1
        if not arg.startswith("-"):
            overrides.append(arg)
            continue
        flags.append(arg)
        takes_value = arg in _VALUED_FLAGS
        if takes_value and i >= len(args):
            raise ConfigError(f"{arg} needs a value")
        if takes_value or (arg in ("--info", "-i") and i < len(args) and args[i] in _INFO_TOPICS):
            flags.append(args[i])
            i += 1
    return flags, overrides


def cli_flags(
    args: list[str],
    prog: str,
    doc: str,
    config_dir: str,
    config_name: str,
    schema_cls: type,
    groups: Collection[str] = (),
) -> list[str] | None:
    """Handle the flags of a CLI that composes its config itself (not ``hydra.main``): ``--help``
    prints ``doc``, the config groups and the composed config; ``--cfg job`` the config that
    the overrides compose. Returns the overrides to run with, or ``None`` when a flag was handled
    (the caller exits 0); another flag raises :class:`ConfigError`."""
    flags, overrides = split_flags(args)
    if not flags:
        return overrides
    if flags[0] in ("--help", "-h"):
        print(doc.strip(), end="\n\n")
        for group in groups:
            options = sorted(p.stem for p in Path(config_dir, group).glob("*.yaml"))
            print(f"{group} (group): {', '.join(options)}")
        node = compose_checked(overrides, config_dir, config_name, schema_cls, groups)
        print(f"\nsettings (key=value; the defaults below):\n{OmegaConf.to_yaml(node)}", end="")
        return None
    if flags[:2] in (["--cfg", "job"], ["-c", "job"]) or flags[0] == "--cfg=job":
        node = compose_checked(overrides, config_dir, config_name, schema_cls, groups)
        print(OmegaConf.to_yaml(node), end="")
        return None
    raise ConfigError(f"unknown option {' '.join(flags)!r} for {prog}; accepted: --help, --cfg job")


def compose_checked(
    args: list[str], config_dir: str, config_name: str, schema_cls: type, groups: Collection[str] = ()
) -> DictConfig:
    """Register ``schema_cls`` as ``<config_name>_schema``, check ``args`` (:func:`preflight`) and
    compose ``config_name`` from ``config_dir`` with them (the CLIs that do not use ``hydra.main``)."""
    ConfigStore.instance().store(name=f"{config_name}_schema", node=schema_cls)
    args = preflight(args, config_dir, schema_cls, groups)
    with initialize_config_dir(config_dir=config_dir, version_base=None):
        for _ in range(len(args) + 1):
            try:
                return compose(config_name=config_name, overrides=args)
            except ConfigCompositionException as exc:
                # A key of a free-form mapping (suite.env.FIELD) that the config file does not
                # list: Hydra wants '+' to add it. The schema checked the path, and the mapping's
                # consumer checks the field, so add it as asked.
                added = _added(args, str(exc))
                if added is None:
                    raise ConfigError(str(exc).strip().splitlines()[0]) from None
                args = added
    raise ConfigError(f"cannot compose {config_name} with {args}")


def _added(args: list[str], message: str) -> list[str] | None:
    """``args`` with the override that Hydra's ``message`` asks to append given a '+' (``None``
    when the message asks for something else)."""
    hint = "To append to your config use +"
    if hint not in message:
        return None
    wanted = message.split(hint, 1)[1].strip().splitlines()[0]
    key = wanted.split("=", 1)[0]
    out = [f"+{a}" if a.split("=", 1)[0] == key else a for a in args]
    return out if out != args else None


def _check_option(config_dir: str, group: str, option: str) -> None:
    options = sorted(p.stem for p in Path(config_dir, group).glob("*.yaml"))
    if option not in options:
        raise ConfigError(f"unknown {group} option {option!r}; accepted: {', '.join(options)}")


def _check_key(schema: DictConfig, key: str) -> None:
    node = schema
    parts = key.split(".")
    for depth, part in enumerate(parts):
        if isinstance(node, DictConfig) and _free_form(node):
            return  # a dict[str, Any] field: its keys are checked where the values are used
        if not isinstance(node, DictConfig) or part not in node:
            where = ".".join(parts[:depth]) or "the config"
            accepted = ", ".join(node.keys()) if isinstance(node, DictConfig) else "no sub-keys"
            raise ConfigError(f"unknown config key {key!r}; {where} accepts: {accepted}")
        node = node[part]


def _free_form(node: DictConfig) -> bool:
    """Whether ``node`` is an untyped mapping (``dict[str, Any]`` in the schema)."""
    return OmegaConf.get_type(node) is dict
