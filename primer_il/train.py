"""Train PRIMER's student by DAgger from PARM*:  ``python -m primer_il.train [overrides]``.

    python -m primer_il.train                                   # the default run
    python -m primer_il.train dagger.rounds=2 executor=serial   # Hydra overrides
    python -m primer_il.train -m dagger.alpha=0,70              # a sweep (one run per value)
    python -m primer_il.train resume=runs/2026-12-13/18-00-00   # continue a killed run

Outputs go to ``runs/<date>/<time>/``: ``.hydra/`` (the composed config and overrides),
``tb/`` (TensorBoard events: ``tensorboard --logdir runs``), ``shards/`` (the dataset),
``checkpoints/``, ``state.json`` (progress and each round's numbers), ``curves.png``, the final
``policy.pt`` (with ``dagger.refit_epochs``, also ``refit.pt``: ``DaggerRun.refit``) and
``train.log`` (each round's summary line, time-stamped, as printed; the console also shows the
progress bars). A bad key or value stops the run at start with one line naming it.
"""

from __future__ import annotations

import functools
import json
import logging
import shutil
import sys
from pathlib import Path

import hydra
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from experts.config import override_lines
from experts.expert import Expert
from primer_il.checkpoint import CorruptCheckpointError
from primer_il.config import GROUPS, TrainConfig, register, settings_from
from primer_il.dagger import DaggerRun, TrainSettings
from primer_il.dataset import CorruptShardError
from primer_il.device import describe
from primer_il.executors import ExecutorConfig, make_executor
from primer_il.overrides import ConfigError, preflight
from primer_il.paths import config_dir
from primer_il.rundir import DamagedRunError

CONFIG_DIR = str(config_dir())
#: Writes to ``train.log`` only (configs/train.yaml): the console gets the same lines from tqdm,
#: which keeps them clear of the progress bars.
_LOG = logging.getLogger("primer_il.train")  # not __main__ under python -m


def _say(line: str) -> None:
    tqdm.write(line)
    _LOG.info(line)


def train(
    settings: TrainSettings,
    executor_cfg: ExecutorConfig,
    out_dir: str,
    cfg_yaml: str,
    rebuild_manifest: bool = False,
) -> dict:
    """Run (or resume) DAgger in ``out_dir``; returns the run state with each round's numbers.

    ``rebuild_manifest``: make the shard manifest again from the shards on disk first
    (:mod:`primer_il.rundir`)."""
    from torch.utils.tensorboard import SummaryWriter

    from primer_il.curves import ROUNDS_DIR, plot_curves

    executor = make_executor(executor_cfg, functools.partial(Expert, settings.expert))
    try:
        run = DaggerRun(settings, out_dir, executor, rebuild_manifest)
        _say(f"training on {describe(run.device)}")
        for line in override_lines(settings.expert, settings.env):
            _say(line)
        # Two event streams, so that a killed round is never plotted twice. The per-batch losses
        # (step: optimizer step) are flushed before each round is recorded complete, and those
        # after the last complete batch (run.state["step"]) are purged. The per-round figures
        # (step: round) in tb/rounds/ are written afresh from the run's history.
        tb = Path(out_dir) / "tb"
        batches = SummaryWriter(str(tb), purge_step=run.state["step"] + 1)
        shutil.rmtree(tb / ROUNDS_DIR, ignore_errors=True)
        rounds = SummaryWriter(str(tb / ROUNDS_DIR))
        rounds.add_text("hparams", f"```yaml\n{cfg_yaml}\n```", 0)
        for h in run.state["history"]:
            for tag, value in h.get("scalars", {}).items():  # older runs' records have none
                rounds.add_scalar(tag, value, h["round"])
        if run.completed_rounds:
            _say(f"resuming {out_dir} after round {run.completed_rounds - 1}")

        def log(tag: str, value: float, step: int) -> None:
            (batches if tag.startswith("train/") else rounds).add_scalar(tag, value, step)

        def report(history: dict) -> None:
            rounds.flush()
            _say(_round_line(history))

        chosen = run.run(log, tqdm, after_round=report, sync=batches.flush)
        batches.close()
        rounds.close()
        _say(f"final policy: round {chosen} (best held-out evaluation)")
        refit = run.state.get("refit")
        if refit and settings.dagger.refit_epochs and refit["rounds"] == run.completed_rounds:
            _say(_refit_line(refit))  # not a record left by an earlier, shorter run
    finally:
        executor.close()
    plot_curves(Path(out_dir) / "tb", Path(out_dir) / "curves.png")
    _say(f"policy: {Path(out_dir) / 'policy.pt'}")
    return run.state


def _refit_line(r: dict) -> str:
    line = f"refit: a fresh network on rounds 0..{r['rounds'] - 1}, {r['samples']} samples"
    line += f", {r['epochs']} epochs, loss {r['loss']:.4g}"
    if "eval_success" in r:
        line += f" | eval: success {100 * r['eval_success']:.0f} %, cost {r['eval_cost']:.1f}"
    return line + " -> refit.pt"


def _round_line(h: dict) -> str:
    line = f"round {h['round']}: beta {h['beta']:.2f}, {h['samples']} samples, loss {h['loss']:.4g}"
    if "eval_success" in h:
        line += (
            f" | eval: success {100 * h['eval_success']:.0f} %, cost {h['eval_cost']:.1f}, "
            f"travel {h['eval_travel_time']:.2f} s, FOV {100 * h['eval_fov_rate']:.0f} %, "
            f"compute {h['eval_compute_time_median_ms']:.2f} ms"
        )
    return line


@hydra.main(version_base=None, config_path=CONFIG_DIR, config_name="train")
def _hydra_main(cfg: DictConfig) -> None:
    try:
        settings, executor_cfg = settings_from(cfg, HydraConfig.get().overrides.task)
    except ValueError as exc:
        print(f"primer_il.train: error: {exc}", file=sys.stderr)
        sys.exit(2)
    torch.set_num_threads(settings.torch_threads)
    out_dir = HydraConfig.get().runtime.output_dir
    try:
        train(settings, executor_cfg, out_dir, OmegaConf.to_yaml(cfg), cfg.rebuild_manifest)
    except (CorruptShardError, CorruptCheckpointError, DamagedRunError) as exc:
        # Training on damaged data would be silent; stop and say which file to look at.
        print(f"primer_il.train: error: {exc}", file=sys.stderr)
        sys.exit(1)
    except KeyboardInterrupt:
        print(f"\nprimer_il.train: interrupted; {_kept(Path(out_dir))}", file=sys.stderr)
        sys.exit(130)


def _kept(out_dir: Path) -> str:
    """What an interrupted run left, and the command that continues it."""
    try:
        done = json.loads((out_dir / "state.json").read_text())["completed_rounds"]
    except (OSError, ValueError, KeyError):
        done = 0
    kept = f"rounds 0..{done - 1} are kept" if done else "no round was complete"
    return f"{kept} in {out_dir}; continue with: python -m primer_il.train resume={out_dir}"


def main(argv: list[str] | None = None) -> None:
    register()
    args = sys.argv[1:] if argv is None else argv
    try:
        args = preflight(args, CONFIG_DIR, TrainConfig, (*GROUPS, "mix"), resumable=True)
    except ConfigError as exc:
        print(f"primer_il.train: error: {exc}", file=sys.stderr)
        sys.exit(2)
    sys.argv = [sys.argv[0], *args]
    _hydra_main()


if __name__ == "__main__":
    main()
