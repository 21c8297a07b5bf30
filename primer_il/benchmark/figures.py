"""Figures of a suite (PNG, matplotlib; imported only when a suite writes them)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from primer_il.benchmark.suites import SuiteResult


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def flight_figures(result: SuiteResult, out: Path) -> list[str]:
    """Compute-time distribution, travel time and smoothness (acceleration, jerk) per cell."""
    plt = _pyplot()
    keys = list(result.samples)
    labels = [k.replace(" | ", "\n") for k in keys]
    written = []
    fig, ax = plt.subplots(figsize=(max(6, 1.2 * len(keys)), 4))
    data = [np.maximum(result.samples[k]["compute_ms"], 1e-3) for k in keys]
    ax.boxplot(data, showfliers=False)
    ax.set_xticks(range(1, len(keys) + 1), labels, fontsize=7)
    ax.set_yscale("log")
    ax.set_ylabel("compute time per replan [ms]")
    ax.set_title("Computation time distribution")
    fig.tight_layout()
    fig.savefig(out / "compute_time.png", dpi=110)
    written.append(str(out / "compute_time.png"))
    plt.close(fig)
    fig, axes = plt.subplots(1, 3, figsize=(max(9, 2.4 * len(keys)), 3.6))
    panels = (
        ("travel_time", "travel time [s] (the runs in which every drone arrived)"),
        ("acc_integral", "int |a| dt"),
        ("jerk_integral", "int |j| dt"),
    )
    for ax, (metric, title) in zip(axes, panels, strict=True):
        values = [result.samples[k][metric] for k in keys]
        ax.bar(range(len(keys)), [np.mean(v) if len(v) else 0.0 for v in values], color="#8fb3d9")
        for i, v in enumerate(values):
            ax.plot(np.full(len(v), i), v, "k.", ms=3)
            if not len(v):  # a cell in which no run arrived has no travel time
                ax.text(i, 0.0, "none arrived", rotation=90, ha="center", va="bottom", fontsize=6)
        ax.set_xticks(range(len(keys)), labels, fontsize=6, rotation=90)
        ax.set_title(title, fontsize=9)
    fig.suptitle("Travel time and trajectory smoothness (per episode, mean over drones)", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "travel_smoothness.png", dpi=110)
    written.append(str(out / "travel_smoothness.png"))
    plt.close(fig)
    return written


def scale_figures(result: SuiteResult, out: Path) -> list[str]:
    """Per-drone compute and success against the number of drones, one line per obstacle count."""
    plt = _pyplot()
    fig, (ax_t, ax_s) = plt.subplots(1, 2, figsize=(9, 3.6))
    for planner in sorted({r["planner"] for r in result.rows}):
        for m in sorted({r["obstacles"] for r in result.rows}):
            rows = sorted((r for r in result.rows if r["planner"] == planner and r["obstacles"] == m),
                          key=lambda r: r["drones"])  # fmt: skip
            if not rows:
                continue
            n = [r["drones"] for r in rows]
            style = "-o" if planner == "PRIMER" else "--s"
            ax_t.plot(n, [r["compute_ms_per_drone"] for r in rows], style, label=f"{planner}, {m} obst.")
            ax_s.plot(n, [r["success"] for r in rows], style, label=f"{planner}, {m} obst.")
    sizes = sorted({r["drones"] for r in result.rows})
    for ax in (ax_t, ax_s):
        ax.set_xscale("log", base=2)
        ax.set_xticks(sizes, [str(n) for n in sizes])
    ax_t.set_yscale("log")
    ax_t.set_xlabel("drones")
    ax_t.set_ylabel("compute per drone per replan [ms]")
    ax_s.set_xlabel("drones")
    ax_s.set_ylabel("success [%]")
    ax_t.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(out / "scale.png", dpi=110)
    plt.close(fig)
    return [str(out / "scale.png")]


def speed_figure(result: SuiteResult, out: Path) -> list[str]:
    """Median compute per replan of each timed planner (log scale)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.6))
    labels = [f"{r['what']}\n({r['drones']} drones)" for r in result.rows]
    ax.barh(range(len(labels)), [r["median_ms"] for r in result.rows], color="#8fb3d9")
    ax.set_yticks(range(len(labels)), labels, fontsize=6)
    ax.set_xscale("log")
    ax.set_xlabel("median compute per replan per drone [ms]")
    fig.tight_layout()
    fig.savefig(out / "speed.png", dpi=110)
    plt.close(fig)
    return [str(out / "speed.png")]
