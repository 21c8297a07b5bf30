"""Export the student to a self-contained file for onboard use (TorchScript or ONNX).

    python -m primer_il.export format=onnx                          # the shipped policy
    python -m primer_il.export checkpoint=runs/.../policy.pt format=torchscript out=policy.ts.pt

The file runs without this package (``torch.jit.load`` or ``onnxruntime.InferenceSession``). Its
inputs are float32 ``own (B, 11)``, ``obstacles (B, No, 33)``, ``obstacles_mask (B, No)``,
``agents (B, Na, 33)`` and ``agents_mask (B, Na)`` (the env's observation with a batch axis, filled
slots first), its output ``candidates (B, K, 22)``: K normalized trajectories in [-1, 1] in the
env's action encoding, to be chosen among with :func:`experts.selection.select`. The batch and both
slot axes are dynamic (``B >= 1``, ``No, Na >= 0``; a slot set with no filled slot gives a zero
feature, as in :class:`~primer_il.policy.SlotEncoder`). The weights are the float32 ones (the
planner's int8 MLP, :mod:`primer_il.inference`, is not exported).

A JSON sidecar ``OUT.json`` records the inputs, K, the source checkpoint and its SHA-256. Before it
is moved to ``OUT``, the file is loaded back and compared with the eager policy on random
observations (0 filled slots, all filled, mixed; several batch sizes and slot counts); then one
inference at batch 1 with ``max_obstacles`` / ``max_agents`` slots is timed (median of
``timing_runs``). ``max_obstacles`` / ``max_agents`` only set the slot counts of that check and the
timing: any count runs.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import logging
import os
import statistics
import sys
import time
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from primer_env.core.trajectory import ACTION_DIM
from primer_env.observation import OBS_KEYS, OWN_DIM, SLOT_DIM
from primer_il.checkpoint import PRETRAINED, load_policy
from primer_il.dataset import atomic_write_bytes, sha256
from primer_il.overrides import ConfigError, cli_flags, compose_checked
from primer_il.paths import config_dir
from primer_il.policy import StudentPolicy

CONFIG_DIR = str(config_dir())
FORMATS = ("torchscript", "onnx")
#: The exported file's input names, in the order of its ``forward`` arguments.
INPUT_NAMES: tuple[str, ...] = OBS_KEYS
OUTPUT_NAME = "candidates"
#: Largest accepted difference between the exported file's outputs and the eager policy's.
TOLERANCE = 1e-4
SUFFIXES = {"torchscript": ".torchscript.pt", "onnx": ".onnx"}
# The ONNX exporter traces with symbolic sizes, and two dynamic axes with equal example sizes are
# assumed equal ("duck sizing"): with 4 obstacle and 4 agent slots the graph failed in onnxruntime
# whenever the counts differed. The example sizes are distinct, and above 1 (0 and 1 are
# specialized); any size is checked afterwards.
_EXAMPLE_BATCH, _EXAMPLE_OBSTACLES, _EXAMPLE_AGENTS = 2, 3, 5

Runner = Callable[[dict[str, np.ndarray]], np.ndarray]


class VerificationError(RuntimeError):
    """The exported file's outputs differ from the eager policy's."""


@dataclass
class ExportConfig:
    """``python -m primer_il.export`` settings (``configs/export.yaml``).

    Args:
        checkpoint: the policy to export (a checkpoint or ``policy.pt``; default: the shipped one).
        format: ``torchscript`` or ``onnx``.
        out: the file to write (default: ``runs/export/<checkpoint stem>.torchscript.pt`` /
            ``.onnx``); the sidecar is ``out`` + ``.json``.
        max_obstacles / max_agents: slot counts of the verification and timing observations.
        timing_runs: inferences at batch 1 whose median is reported.
        threads: intra-op threads of the timed runtime (one core, as on board).
    """

    checkpoint: str | None = None
    format: str = "torchscript"
    out: str | None = None
    max_obstacles: int = 4
    max_agents: int = 4
    timing_runs: int = 200
    threads: int = 1

    def __post_init__(self) -> None:
        if self.format not in FORMATS:
            raise ValueError(f"format must be one of {FORMATS}, got {self.format!r}")
        for name, low in (("max_obstacles", 0), ("max_agents", 0), ("timing_runs", 1), ("threads", 1)):
            val = getattr(self, name)
            if not isinstance(val, int) or isinstance(val, bool) or val < low:
                raise ValueError(f"{name} must be an integer >= {low}, got {val!r}")


class _ExportSlotEncoder(nn.Module):
    """:class:`~primer_il.policy.SlotEncoder` without its data-dependent branch.

    The eager encoder returns zeros early when no slot is filled (an LSTM cannot run over zero
    steps); a traced or scripted graph must not depend on that test. Here one zero slot is appended,
    so the LSTM always has a step; as it is causal, that slot does not change the outputs before it.
    The feature is read at the last filled slot and multiplied by 0 where none is filled.
    """

    def __init__(self, lstm: nn.LSTM) -> None:
        super().__init__()
        self.lstm = lstm

    def forward(self, slots: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        pad = slots.new_zeros((slots.shape[0], 1, slots.shape[2]))
        out, _ = self.lstm(torch.cat([slots, pad], dim=1))
        count = mask.sum(dim=1).round().long()  # filled slots form a prefix
        last = (count - 1).clamp(min=0)
        feature = out.gather(1, last.view(-1, 1, 1).expand(-1, 1, out.shape[2])).squeeze(1)
        return feature * (count > 0).unsqueeze(1).to(feature.dtype)


class ExportablePolicy(nn.Module):
    """The forward of :class:`StudentPolicy` with five tensor inputs, for tracing and scripting.

    Holds copies of the trained LSTMs, MLP and normalization buffers (later training of the source
    policy does not change it).
    """

    def __init__(self, policy: StudentPolicy) -> None:
        super().__init__()
        policy = copy.deepcopy(policy).eval()
        self.num_candidates = policy.config.num_candidates
        self.action_dim = ACTION_DIM  # an attribute: a scripted graph cannot read module globals
        self.obstacles = _ExportSlotEncoder(policy.obstacles.lstm)
        self.agents = _ExportSlotEncoder(policy.agents.lstm)
        self.mlp = policy.mlp
        for name in ("own_mean", "own_std", "slot_mean", "slot_std"):
            self.register_buffer(name, getattr(policy, name))
        self.eval()

    def forward(
        self,
        own: torch.Tensor,
        obstacles: torch.Tensor,
        obstacles_mask: torch.Tensor,
        agents: torch.Tensor,
        agents_mask: torch.Tensor,
    ) -> torch.Tensor:
        """Candidates ``(B, K, 22)`` in [-1, 1] for a batch of observations (see the module doc)."""
        own = (own - self.own_mean) / self.own_std
        obstacles = (obstacles - self.slot_mean) / self.slot_std
        agents = (agents - self.slot_mean) / self.slot_std
        features = torch.cat(
            [own, self.obstacles(obstacles, obstacles_mask), self.agents(agents, agents_mask)], dim=1
        )
        return torch.tanh(self.mlp(features)).view(-1, self.num_candidates, self.action_dim)


def random_observations(
    rng: np.random.Generator, batch: int, num_obstacles: int, num_agents: int, filled: str = "mixed"
) -> dict[str, np.ndarray]:
    """A batch of valid observations: entries in [-1, 1], filled slots first, zero padding.

    ``filled`` is ``"none"``, ``"all"`` or ``"mixed"`` (each observation draws its own counts).
    """

    def group(num: int) -> tuple[np.ndarray, np.ndarray]:
        if filled == "none":
            counts = np.zeros(batch, int)
        elif filled == "all":
            counts = np.full(batch, num)
        else:
            counts = rng.integers(0, num + 1, batch)
        mask = (np.arange(num)[None] < counts[:, None]).astype(np.float32)
        slots = rng.uniform(-1.0, 1.0, (batch, num, SLOT_DIM)).astype(np.float32) * mask[..., None]
        return slots, mask

    obstacles, obstacles_mask = group(num_obstacles)
    agents, agents_mask = group(num_agents)
    own = rng.uniform(-1.0, 1.0, (batch, OWN_DIM)).astype(np.float32)
    return {
        "own": own,
        "obstacles": obstacles,
        "obstacles_mask": obstacles_mask,
        "agents": agents,
        "agents_mask": agents_mask,
    }


def eager_outputs(policy: StudentPolicy, obs: dict[str, np.ndarray]) -> np.ndarray:
    """The eager policy's ``(B, K, 22)`` float32 outputs for a batch of numpy observations."""
    with torch.inference_mode():
        return policy({k: torch.from_numpy(v) for k, v in obs.items()}).numpy()


def export_torchscript(policy: StudentPolicy, path: str | os.PathLike) -> None:
    """Write ``policy`` as a scripted module (``torch.jit.load(path)(own, obstacles, ...)``)."""
    # Scripting, not tracing: tracing would record this example's sizes where the graph reads a
    # tensor's shape, and warn about it; the scripted graph keeps every size symbolic.
    scripted = torch.jit.script(ExportablePolicy(policy))
    torch.jit.save(scripted, str(path))


def export_onnx(policy: StudentPolicy, path: str | os.PathLike) -> int:
    """Write ``policy`` as a self-contained ONNX model (weights inside); returns its opset."""
    try:
        import onnx  # noqa: F401 (the exporter needs both)
        import onnxscript  # noqa: F401
    except ImportError as exc:
        raise ValueError(
            f"format=onnx needs the onnx and onnxscript packages ({exc}); pip install 'primer[export]'"
        ) from None
    module = ExportablePolicy(policy)
    example = random_observations(
        np.random.default_rng(0), _EXAMPLE_BATCH, _EXAMPLE_OBSTACLES, _EXAMPLE_AGENTS
    )
    batch = torch.export.Dim("batch", min=1)
    obstacle_slots = torch.export.Dim("obstacle_slots", min=0)
    agent_slots = torch.export.Dim("agent_slots", min=0)
    dynamic = {
        "own": {0: batch},
        "obstacles": {0: batch, 1: obstacle_slots},
        "obstacles_mask": {0: batch, 1: obstacle_slots},
        "agents": {0: batch, 1: agent_slots},
        "agents_mask": {0: batch, 1: agent_slots},
    }
    # The torch.export-based exporter (the default since torch 2.9; the TorchScript-based one is
    # deprecated). Its internal deprecation and "attribute assigned during export" warnings are
    # noise here: the written file is checked against the eager policy afterwards. So are its log
    # lines about torchvision's operators (not used here) being skipped.
    logger = logging.getLogger("torch.onnx")
    level = logger.level
    logger.setLevel(logging.ERROR)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            program = torch.onnx.export(
                module,
                tuple(torch.from_numpy(example[k]) for k in INPUT_NAMES),
                input_names=list(INPUT_NAMES),
                output_names=[OUTPUT_NAME],
                dynamic_shapes=dynamic,
                dynamo=True,
                external_data=False,  # one file: the weights inside the model
                verbose=False,
            )
            program.save(str(path), external_data=False)
    finally:
        logger.setLevel(level)
    return max(op.version for op in program.model_proto.opset_import if op.domain in ("", "ai.onnx"))


def load_runner(path: str | os.PathLike, fmt: str, threads: int = 1) -> Runner | None:
    """A function from numpy observations to the file's numpy outputs (the way a user runs it),
    or ``None`` for ``onnx`` when onnxruntime is not installed."""
    if fmt == "torchscript":
        module = torch.jit.load(str(path)).eval()

        def run_torchscript(obs: dict[str, np.ndarray]) -> np.ndarray:
            with torch.no_grad():
                return module(*(torch.from_numpy(obs[k]) for k in INPUT_NAMES)).numpy()

        return run_torchscript
    try:
        import onnxruntime
    except ImportError:
        return None
    options = onnxruntime.SessionOptions()
    options.intra_op_num_threads = threads
    options.inter_op_num_threads = 1
    session = onnxruntime.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])

    def run_onnx(obs: dict[str, np.ndarray]) -> np.ndarray:
        return session.run([OUTPUT_NAME], {k: obs[k] for k in INPUT_NAMES})[0]

    return run_onnx


def max_difference(runner: Runner, policy: StudentPolicy, max_obstacles: int, max_agents: int) -> float:
    """Largest ``|file - eager|`` over random observations with 0, all and mixed filled slots, at
    batch 1 and 5, with the given slot counts and with none, one and one more than given."""
    rng = np.random.default_rng(0)
    shapes = {(max_obstacles, max_agents), (0, 0), (1, max_agents + 1), (max_obstacles + 1, 0)}
    worst = 0.0
    for num_obstacles, num_agents in sorted(shapes):
        for batch in (1, 5):
            for filled in ("none", "all", "mixed"):
                obs = random_observations(rng, batch, num_obstacles, num_agents, filled)
                got = runner(obs)
                want = eager_outputs(policy, obs)
                if got.shape != want.shape:
                    raise VerificationError(f"output shape {got.shape} != the eager policy's {want.shape}")
                worst = max(worst, float(np.abs(got - want).max()))
    return worst


def median_latency(runner: Runner, max_obstacles: int, max_agents: int, runs: int) -> float:
    """Median seconds of one inference at batch 1 (mixed filled slots), after a warm-up."""
    obs = random_observations(np.random.default_rng(1), 1, max_obstacles, max_agents)
    for _ in range(min(20, runs)):  # first calls allocate (and, for TorchScript, optimize the graph)
        runner(obs)
    times = []
    for _ in range(runs):
        started = time.perf_counter()
        runner(obs)
        times.append(time.perf_counter() - started)
    return statistics.median(times)


#: Where an export goes without ``out=``: like the other CLIs' outputs, under ``runs/``.
EXPORT_DIR = Path("runs") / "export"


def default_out(checkpoint: Path, fmt: str) -> Path:
    """``runs/export/<checkpoint stem><suffix>`` (never the working directory itself, nor next to
    the shipped policy, which may lie in a read-only installation)."""
    return EXPORT_DIR / (checkpoint.stem + SUFFIXES[fmt])


def sidecar(path: Path, fmt: str, policy: StudentPolicy, checkpoint: Path, **extra: Any) -> dict[str, Any]:
    """The sidecar's content: what a user of the file needs to feed it and where it came from."""
    k = policy.config.num_candidates
    shapes = {
        "own": ["batch", OWN_DIM],
        "obstacles": ["batch", "obstacle_slots", SLOT_DIM],
        "obstacles_mask": ["batch", "obstacle_slots"],
        "agents": ["batch", "agent_slots", SLOT_DIM],
        "agents_mask": ["batch", "agent_slots"],
    }
    return {
        "file": path.name,
        "format": fmt,
        "inputs": [{"name": n, "shape": shapes[n], "dtype": "float32"} for n in INPUT_NAMES],
        "outputs": [{"name": OUTPUT_NAME, "shape": ["batch", k, ACTION_DIM], "dtype": "float32"}],
        "dynamic_axes": {"batch": ">= 1", "obstacle_slots": ">= 0", "agent_slots": ">= 0"},
        "num_candidates": k,
        "action_dim": ACTION_DIM,
        "notes": "inputs: the env's observation encoding with a batch axis, filled slots first "
        "(mask 1), padding after (mask 0); outputs: K normalized trajectories in [-1, 1] in the "
        "env's action encoding, float32 weights (choose one with experts.selection.select)",
        "source_checkpoint": str(checkpoint),
        "source_sha256": sha256(checkpoint.read_bytes()),
        "policy_config": dataclasses.asdict(policy.config),
        "torch_version": torch.__version__,
        "exported": time.strftime("%Y-%m-%d %H:%M:%S"),
        **extra,
    }


def run(cfg: ExportConfig) -> tuple[Path, dict[str, Any]]:
    """Export, verify, time and write the file and its sidecar; returns the file's path and the
    sidecar's content (``latency_ms`` is ``None`` when the file could not be run here)."""
    checkpoint = Path(cfg.checkpoint) if cfg.checkpoint is not None else PRETRAINED
    out = Path(cfg.out) if cfg.out is not None else default_out(checkpoint, cfg.format)
    if out.is_dir():
        raise ValueError(f"out={str(out)!r} is a directory; give the file to write")
    policy = load_policy(checkpoint)
    out.parent.mkdir(parents=True, exist_ok=True)
    # Written under a temporary name first: a file that fails the check never appears at ``out``.
    tmp = out.with_name(f".{out.name}.tmp")
    extra: dict[str, Any] = {}
    try:
        if cfg.format == "torchscript":
            export_torchscript(policy, tmp)
        else:
            extra["opset"] = export_onnx(policy, tmp)
        torch.set_num_threads(cfg.threads)
        runner = load_runner(tmp, cfg.format, cfg.threads)
        diff = latency = None
        if runner is not None:
            diff = max_difference(runner, policy, cfg.max_obstacles, cfg.max_agents)
            if not diff < TOLERANCE:  # also catches NaN
                raise VerificationError(
                    f"the exported {cfg.format} file differs from the eager policy by {diff:.3g} "
                    f"(> {TOLERANCE}); nothing written"
                )
            latency = median_latency(runner, cfg.max_obstacles, cfg.max_agents, cfg.timing_runs)
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)
    info = sidecar(
        out,
        cfg.format,
        policy,
        checkpoint.resolve(),
        **extra,
        max_abs_diff_vs_eager=diff,
        latency_ms=None if latency is None else latency * 1e3,
        timing={
            "runs": cfg.timing_runs,
            "batch": 1,
            "obstacle_slots": cfg.max_obstacles,
            "agent_slots": cfg.max_agents,
            "threads": cfg.threads,
        },
    )
    atomic_write_bytes(sidecar_path(out), (json.dumps(info, indent=1) + "\n").encode())
    return out, info


def sidecar_path(out: str | os.PathLike) -> Path:
    """``OUT.json`` (``primer.onnx`` -> ``primer.onnx.json``)."""
    out = Path(out)
    return out.with_name(out.name + ".json")


def main(argv: list[str] | None = None) -> None:
    """The command line (see the module docstring); a bad setting exits 2 with one line."""
    args = sys.argv[1:] if argv is None else argv
    try:
        args = cli_flags(args, "primer_il.export", __doc__, CONFIG_DIR, "export", ExportConfig)
        if args is None:
            return
        node = compose_checked(args, CONFIG_DIR, "export", ExportConfig)
        cfg = ExportConfig(**{k: node[k] for k in node})
        out, info = run(cfg)
    except (ConfigError, ValueError, FileNotFoundError) as exc:
        print(f"primer_il.export: error: {exc}", file=sys.stderr)
        sys.exit(2)
    except VerificationError as exc:
        print(f"primer_il.export: error: {exc}", file=sys.stderr)
        sys.exit(1)
    size = out.stat().st_size / 1e6
    print(f"wrote {out} ({cfg.format}, {size:.1f} MB, K={info['num_candidates']}) and {sidecar_path(out)}")
    if info["latency_ms"] is None:
        print("not verified or timed: onnxruntime is not installed")
        return
    print(
        f"verified: max |exported - eager| = {info['max_abs_diff_vs_eager']:.2g} "
        f"(0 / all / mixed filled slots, batch 1 and 5)"
    )
    print(
        f"timing: median {info['latency_ms']:.3f} ms over {cfg.timing_runs} inferences at batch 1 "
        f"({cfg.max_obstacles} obstacle + {cfg.max_agents} agent slots, {cfg.threads} thread(s), "
        f"{'torch.jit' if cfg.format == 'torchscript' else 'onnxruntime CPU'})"
    )


if __name__ == "__main__":
    main()
