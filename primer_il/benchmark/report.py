"""Result files of a suite: ``results.json``, ``results.csv`` and ``results.md`` (ours beside the paper's)."""

from __future__ import annotations

import csv
import math
import os
import platform
import shutil
from pathlib import Path
from typing import Any

from primer_il import jsonfile
from primer_il.benchmark.config import SuiteSettings, student_options
from primer_il.benchmark.paper import PAPER_MULTI, PAPER_SINGLE, PAPER_SPEEDUP
from primer_il.benchmark.suites import SuiteResult

ROOT = Path(__file__).resolve().parents[2]

#: Column headers of the Markdown tables.
HEADERS = {
    "env": "env", "planner": "planner", "trajs": "trajs", "runs": "runs", "cost": "avg cost",
    "compute_ms": "compute [ms]", "success": "success [%]", "success_lo": "success CI low [%]",
    "success_hi": "success CI high [%]", "obst_failure": "obst. failure [%]",
    "dyn_failure": "dyn. failure [%]", "travel_time": "travel [s]", "fov_rate": "FOV [%]",
    "max_cont_fov_frames": "max cont. FOV frames", "transl_viol": "transl. viol. [%]",
    "yaw_viol": "yaw viol. [%]", "collisions_dd": "drone-drone coll.", "collisions_do": "drone-obst. coll.",
    "collisions_stale": "of which stale track",
    "what": "what", "drones": "drones", "obstacles": "obstacles", "median_ms": "median [ms]",
    "ratio": "ratio to PRIMER", "network_selection_ms": "network + selection [ms]",
    "check_ms": "check, mean per plan [ms]", "compute_mean_ms": "compute mean [ms]",
    "compute_ms_per_drone": "compute per drone [ms]",
    "compute_mean_ms_per_drone": "compute mean per drone [ms]",
    "cost_time": "time term", "cost_final": "final term", "cost_fov": "FOV term", "cost_yaw": "yaw term",
    "paired_runs": "paired runs", "cost_vs_ref": "cost vs ref", "cost_vs_ref_se": "its std. error",
    "cost_vs_ref_pct": "cost vs ref [%]",
}  # fmt: skip


def machine(cpuinfo: str | None = None) -> str:
    """The CPU model, with its family, model number and clock where ``/proc/cpuinfo`` gives them
    (two CPUs of one model name can differ several times in speed), and the core count, for the
    result files. ``cpuinfo``: that file's text (read from /proc when ``None``)."""
    if cpuinfo is None:
        try:
            cpuinfo = Path("/proc/cpuinfo").read_text()
        except OSError:
            cpuinfo = ""
    fields: dict[str, str] = {}
    for line in cpuinfo.splitlines():
        key, sep, value = line.partition(":")
        if not sep:
            if fields:  # the first processor's block is enough
                break
            continue
        fields.setdefault(key.strip(), value.strip())
    model = fields.get("model name") or platform.processor() or platform.machine()
    details = [
        f"{label} {fields[key]}"
        for key, label in (("cpu family", "family"), ("model", "model"))
        if key in fields
    ]
    try:
        details.append(f"{float(fields['cpu MHz']):.0f} MHz")
    except (KeyError, ValueError):  # not reported, or not a number: leave the clock out
        pass
    if details:
        model += f" ({', '.join(details)})"
    return f"{model}, {os.cpu_count()} cores"


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        if math.isnan(value):
            return "-"
        return f"{value:.4g}" if abs(value) < 1e5 else f"{value:.3e}"
    return str(value)


def markdown_table(columns: list[str], rows: list[dict[str, Any]]) -> str:
    lines = ["| " + " | ".join(HEADERS.get(c, c) for c in columns) + " |", "|---" * len(columns) + "|"]
    lines += ["| " + " | ".join(_fmt(row.get(c, "")) for c in columns) + " |" for row in rows]
    return "\n".join(lines)


def paper_table(suite: str) -> tuple[list[str], list[dict[str, Any]]] | None:
    if suite == "paper_single":
        return ["planner", "cost", "compute_ms", "success", "obst_failure", "dyn_failure"], PAPER_SINGLE
    if suite == "paper_multi":
        return ["env", "planner", "trajs", "compute_ms", "success", "travel_time", "fov_rate",
                "max_cont_fov_frames", "transl_viol", "yaw_viol"], PAPER_MULTI  # fmt: skip
    return None


def side_by_side(
    columns: list[str], rows: list[dict[str, Any]], paper: tuple[list[str], list[dict[str, Any]]]
) -> str:
    """Our rows with the paper's value beside ours (``ours / paper``) in every column the paper's
    table has; rows are matched on env, planner and trajectories (planner alone for one env)."""
    paper_columns, paper_rows = paper
    keys = [k for k in ("env", "planner", "trajs") if k in paper_columns]  # single trefoil: planner
    theirs = {tuple(r[k] for k in keys): r for r in paper_rows}
    shown = [c for c in columns if c in paper_columns or c in ("env", "planner", "trajs", "runs")]
    out = []
    for row in rows:
        ref = theirs.get(tuple(row.get(k) for k in keys), {})
        out.append({
            c: row[c] if c in keys or c == "runs" or c not in ref else f"{_fmt(row[c])} / {_fmt(ref[c])}"
            for c in shown
        })  # fmt: skip
    return markdown_table(shown, out)


def write(out: Path, s: SuiteSettings, result: SuiteResult, command: str, figures: list[str]) -> None:
    """Write the three result files into ``out``."""
    seeds = s.seeds if result.seeds is None else result.seeds
    payload = {
        "suite": s.name, "command": command, "quick": s.quick, "seeds": seeds,
        "checkpoint": s.checkpoint or "shipped policy (primer_il/pretrained/primer.pt)",
        **student_options(s),
        "precision": s.precision, "machine": machine(),
        "columns": result.columns, "rows": result.rows, "notes": result.notes,
        "episodes": {k: [{kk: vv for kk, vv in e.items() if kk != "compute_times_ms"} for e in eps]
                     for k, eps in result.episodes.items()},
    }  # fmt: skip
    # Strict JSON: a column that does not apply (NaN) is null.
    (out / "results.json").write_text(jsonfile.dumps(payload))
    with open(out / "results.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=result.columns, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(jsonfile.finite_or_none(result.rows))  # NaN: an empty field
    if result.sample is None:
        span = f"{s.seeds[0]}..{s.seeds[-1]}" if len(s.seeds) > 1 else str(s.seeds[0])
        sample = f"{len(s.seeds)} episode(s) per cell, seeds {span}"
    else:
        sample = result.sample
    text = [
        f"# Benchmark `{s.name}`{' (quick)' if s.quick else ''}",
        "",
        f"Command: `{command}`",
        "",
        f"{sample}; student: {payload['checkpoint']}, "
        f"MLP precision {s.precision}, {_candidates()}{_options(s)}; machine: {payload['machine']}, "
        + (
            "one thread per planner."
            if s.expert_processes == 1
            else f"one thread for the student, {s.expert_processes} solve processes for an expert."
        ),
        "",
        "## Ours",
        "",
        markdown_table(main_columns(result), result.rows),
    ]
    for title, table in further_tables(result):
        text += ["", f"## {title}", "", table]
    paper = paper_table(s.name)
    if paper is not None:
        text += ["", "## The paper's (i9-9900K, 16 threads)", "", markdown_table(*paper)]
        text += [
            "",
            "## Side by side (ours / the paper's)",
            "",
            side_by_side(main_columns(result), result.rows, paper),
        ]
    if s.name == "speed":
        text += [
            "",
            f"The paper's headline ratio: {PAPER_SPEEDUP:.0f}x (PARM* 4495.8 ms / PRIMER 0.8008 ms).",
        ]
    if result.notes:
        text += ["", "## Notes", "", *[f"- {n}" for n in result.notes]]
    if figures:
        text += ["", "## Figures", "", *[f"![{Path(f).stem}]({Path(f).name})" for f in figures]]
    (out / "results.md").write_text("\n".join(text) + "\n")


def further_tables(result: SuiteResult) -> list[tuple[str, str]]:
    """``(title, Markdown table)`` of each further table of ``result`` (``result.tables``)."""
    return [(title, markdown_table(columns, result.rows)) for title, columns in result.tables.items()]


def main_columns(result: SuiteResult) -> list[str]:
    """The main table's columns: those that no further table (``result.tables``) shows."""
    shown = {c for columns in result.tables.values() for c in columns if c not in ("planner", "trajs")}
    return [c for c in result.columns if c not in shown]


def publish(out: Path, docs: Path) -> None:
    """Copy a run's result files and figures to ``docs`` (replacing the previous ones)."""
    if docs.exists():
        shutil.rmtree(docs)
    docs.mkdir(parents=True)
    for path in out.iterdir():
        if path.suffix in {".json", ".csv", ".md", ".png", ".gif"}:
            shutil.copy2(path, docs / path.name)


def _options(s: SuiteSettings) -> str:
    """The student's companions and clearance, as flown."""
    options = student_options(s)
    text = ""
    if options["companions"]:
        names = ", ".join(_short(c) for c in options["companions"])
        text += f", with the candidates of {names} beside them (each with its mirrored ones)"
    return text + f", clearance {options['clearance']:g} m"


def _short(path: str) -> str:
    """A path relative to the repository when it lies inside it (the shipped files do)."""
    try:
        return str(Path(path).resolve().relative_to(ROOT))
    except ValueError:
        return path


def _candidates() -> str:
    """How many candidates the student's selection sees (the planner's default)."""
    from primer_il.planner import MIRROR

    return "6 candidates and their 6 mirrored ones" if MIRROR else "6 candidates"
