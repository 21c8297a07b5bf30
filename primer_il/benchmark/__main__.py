"""Regenerate the paper's tables beside ours: ``python -m primer_il.benchmark suite=NAME``.

    python -m primer_il.benchmark suite=paper_single             # PRIMER vs PARM*, one trefoil
    python -m primer_il.benchmark suite=paper_multi               # the position-exchange table
    python -m primer_il.benchmark suite=speed                     # expert / student compute ratio
    python -m primer_il.benchmark suite=scale                     # 1..32 drones, 2..16 obstacles
    python -m primer_il.benchmark suite=paper_multi quick=true    # 2 seeds per cell, not published
    python -m primer_il.benchmark suite=scale run_dir=runs/benchmark/scale/2026-12-13_20-00-00  # resume

Writes ``results.json``, ``results.csv``, ``results.md`` and PNG figures under
``runs/benchmark/<suite>/<date-time>/`` and (a full run, unless ``publish=false``) copies them to
``docs/results/<suite>/``. Every
finished episode is logged first (``episodes.jsonl``): a killed run given the same ``run_dir``
resumes without flying an episode twice. The student is the shipped policy unless
``checkpoint=PATH`` is given.
"""

from __future__ import annotations

import shlex
import sys
import time
from pathlib import Path

from omegaconf import DictConfig, OmegaConf, open_dict
from tqdm import tqdm

from primer_env.config import EnvConfig
from primer_il.benchmark import figures, report, video
from primer_il.benchmark.config import BenchmarkConfig, SuiteSettings, env_kwargs, settings, student_config
from primer_il.benchmark.episodes import EpisodeLog, check_flown_with, flown_with
from primer_il.benchmark.suites import SUITES, SuiteResult
from primer_il.overrides import ConfigError, cli_flags, compose_checked
from primer_il.paths import config_dir, results_dir

CONFIG_DIR = str(config_dir() / "benchmark")


class Interrupted(Exception):
    """Ctrl-C during a run: its finished episodes are in ``out``'s log, and a resume flies the rest."""

    def __init__(self, out: Path, episodes: int) -> None:
        super().__init__(str(out))
        self.out, self.episodes = out, episodes


def compose_config(args: list[str]) -> BenchmarkConfig:
    """The validated config of ``args``. A ``suite.FIELD=...`` given on the command line wins over
    the suite's ``quick:`` block, which otherwise replaces that field in a quick run."""
    cfg = compose_checked(args, CONFIG_DIR, "benchmark", BenchmarkConfig, ("suite",))
    quick = cfg.suite.get("quick") or {}
    with open_dict(cfg):
        _keep_explicit(args, cfg, quick)
    return OmegaConf.to_object(cfg)


def _keep_explicit(args: list[str], cfg: DictConfig, quick: DictConfig) -> None:
    for arg in args:
        key = arg.split("=", 1)[0].lstrip("+~")
        if key.startswith("suite.") and "=" in arg:
            field = key.split(".")[1]
            if field == "seeds" and "seeds" in quick:
                quick["seeds"] = cfg.suite.seeds  # suite.seeds=N with quick=true: N seeds
            elif field != "quick" and field in quick:
                del quick[field]


def run(cfg: BenchmarkConfig, command: str) -> tuple[Path, SuiteResult, bool]:
    """Run the configured suite; returns its output directory, its result and whether it was
    published to ``docs/results/``."""
    s = settings(cfg)
    if s.name not in SUITES:
        raise ValueError(f"suite.name must be one of {sorted(SUITES)}, got {s.name!r}")
    out = (
        Path(cfg.run_dir)
        if cfg.run_dir
        else Path(cfg.output_root) / s.name / time.strftime("%Y-%m-%d_%H-%M-%S")
    )
    out.mkdir(parents=True, exist_ok=True)
    check_flown_with(out / "flown_with.json", flown_with(s))
    log = EpisodeLog(out / "episodes.jsonl")
    if log.skipped:
        print(f"primer_il.benchmark: warning: {log.report()}", file=sys.stderr)
    print(f"benchmark {s.name}: {out} ({len(log)} episodes already done; resume with run_dir={out})")
    bar = tqdm(desc=s.name, unit=" ep", dynamic_ncols=True)
    try:
        result = SUITES[s.name](s, log, lambda what: (bar.set_postfix_str(what[-40:]), bar.update()))
    except KeyboardInterrupt:
        raise Interrupted(out, len(log)) from None
    finally:
        bar.close()
    written = _figures(s, result, out)
    report.write(out, s, result, command, written)
    if s.publish:
        report.publish(out, results_dir() / s.name)
    return out, result, s.publish


def _figures(s: SuiteSettings, result: SuiteResult, out: Path) -> list[str]:
    if s.name in ("paper_single", "paper_multi"):
        written = figures.flight_figures(result, out)
    elif s.name == "scale":
        written = figures.scale_figures(result, out)
    else:
        written = figures.speed_figure(result, out)
    if s.video:
        from primer_il.planners import build_planner

        cell = s.cells[-1]  # the largest environment of the suite
        fields = {k: v for k, v in cell.items() if k != "label"}
        kwargs = env_kwargs(s.env, **fields)
        planner = build_planner(student_config(s), EnvConfig(**kwargs))
        video.record(planner, kwargs, s.seeds[0], out / "exchange.gif")
        written.append(str(out / "exchange.gif"))
    return written


def reproducing_command(args: list[str]) -> str:
    """The command that flies the same table: ``args`` without ``run_dir=``, which only says where
    a run is stored (and is resumed from), so that a published table names no private folder."""
    kept = [a for a in args if not a.startswith("run_dir=")]
    return "python -m primer_il.benchmark " + " ".join(shlex.quote(a) for a in kept)


def main(argv: list[str] | None = None) -> None:
    args = sys.argv[1:] if argv is None else argv
    try:
        args = cli_flags(
            args, "primer_il.benchmark", __doc__, CONFIG_DIR, "benchmark", BenchmarkConfig, ("suite",)
        )
        if args is None:
            return
        command = reproducing_command(args)
        cfg = compose_config(args)
        out, result, published = run(cfg, command.strip())
    except (ConfigError, ValueError, FileNotFoundError) as exc:
        print(f"primer_il.benchmark: error: {exc}", file=sys.stderr)
        sys.exit(2)
    except Interrupted as stop:
        print(
            f"primer_il.benchmark: interrupted; {stop.episodes} finished episodes are kept in {stop.out}; "
            f"continue with: {reproducing_command(args)} run_dir={stop.out}",
            file=sys.stderr,
        )
        sys.exit(130)
    print(report.markdown_table(report.main_columns(result), result.rows))
    for title, table in report.further_tables(result):
        print(f"\n{title}:\n{table}")
    print(f"wrote {out}/results.md" + (f" and {results_dir() / cfg.suite.name}/" if published else ""))


if __name__ == "__main__":
    main()
