"""Training curves from a run's TensorBoard events, as a PNG (``python -m primer_il.curves``)."""

from __future__ import annotations

import argparse
from pathlib import Path

PANELS = (
    ("train/loss", "train/loss_pos", "train/loss_yaw"),
    ("eval/success_rate", "eval/fov_rate"),
    ("eval/cost",),
    ("expert/solve_time_ms", "eval/compute_time_ms"),
)


#: The subdirectory of a run's ``tb/`` holding the per-round scalars (step = DAgger round); the
#: per-batch ``train/*`` losses (step = optimizer step) are in ``tb/`` itself.
ROUNDS_DIR = "rounds"


def read_scalars(log_dir: str | Path) -> dict[str, tuple[list[int], list[float]]]:
    """Every scalar tag in ``log_dir`` and its ``rounds/`` subdirectory: ``tag -> (steps, values)``."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    out = {}
    for directory in (Path(log_dir), Path(log_dir) / ROUNDS_DIR):
        if not directory.is_dir():
            continue
        acc = EventAccumulator(str(directory), size_guidance={"scalars": 0})
        acc.Reload()
        for tag in acc.Tags()["scalars"]:
            events = acc.Scalars(tag)
            out[tag] = ([e.step for e in events], [e.value for e in events])
    return out


def _smooth(values: list[float], weight: float = 0.98) -> list[float]:
    out, acc = [], values[0] if values else 0.0
    for val in values:
        acc = weight * acc + (1.0 - weight) * val
        out.append(acc)
    return out


def plot_curves(log_dir: str | Path, path: str | Path) -> Path:
    """Plot the loss, evaluation and timing curves of one run into ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scalars = read_scalars(log_dir)
    fig, axes = plt.subplots(1, len(PANELS), figsize=(4.2 * len(PANELS), 3.4))
    for ax, tags in zip(axes, PANELS, strict=True):
        per_step = tags[0].startswith("train")
        for tag in tags:
            if tag not in scalars:
                continue
            steps, values = scalars[tag]
            if per_step:  # per-batch losses are noisy: a faint raw line under a moving average
                (line,) = ax.plot(steps, values, alpha=0.15, linewidth=0.5)
                ax.plot(steps, _smooth(values), color=line.get_color(), label=f"{tag} (EMA)")
            else:
                ax.plot(steps, values, marker=".", label=tag)
        ax.set_xlabel("optimizer step" if per_step else "DAgger round")
        if per_step or tags[0] == "eval/cost":
            ax.set_yscale("log")
        ax.grid(alpha=0.3)
        if ax.lines:
            ax.legend(fontsize=7)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", help="a training run directory (holds tb/)")
    parser.add_argument("out", help="PNG path to write")
    args = parser.parse_args(argv)
    print(plot_curves(Path(args.run_dir) / "tb", args.out))


if __name__ == "__main__":
    main()
