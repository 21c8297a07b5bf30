"""Checkpoints (policy, optimizer, progress) written atomically and checksummed, and policy loading."""

from __future__ import annotations

import dataclasses
import io
import os
from pathlib import Path
from typing import Any

import torch

from primer_il.dataset import atomic_write_bytes, sha256
from primer_il.policy import PolicyConfig, StudentPolicy

#: The policy shipped with the package (the default training run's ``policy.pt`` in half
#: precision); ``pretrained/primer.json`` records where it came from. Loaded when no checkpoint
#: is given to ``primer_il.evaluate`` or ``primer_il.benchmark``.
PRETRAINED = Path(__file__).resolve().parent / "pretrained" / "primer.pt"
#: The second shipped network, whose candidates the shipped planner proposes beside the policy's
#: (:data:`primer_il.planner.COMPANIONS`); ``pretrained/companion.json`` records its origin.
PRETRAINED_COMPANION = PRETRAINED.with_name("companion.pt")


class CorruptCheckpointError(RuntimeError):
    """A checkpoint does not match the checksum recorded when it was written."""


def save(path: str | os.PathLike, policy: StudentPolicy, **extra: Any) -> str:
    """Write the policy (its config and weights) and ``extra`` entries to ``path`` atomically.

    Returns the file's SHA-256, for the run's records (:func:`verify`).
    """
    buf = io.BytesIO()
    payload = {
        "policy_config": dataclasses.asdict(policy.config),
        "state_dict": policy.state_dict(),
        **extra,
    }
    torch.save(payload, buf)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    data = buf.getvalue()
    atomic_write_bytes(path, data, point="checkpoint_write")
    return sha256(data)


def verify(path: str | os.PathLike, expected: str) -> None:
    """Raise :class:`CorruptCheckpointError` unless ``path`` exists and has the SHA-256 ``expected``."""
    path = Path(path)
    try:
        actual = sha256(path.read_bytes())
    except OSError as exc:
        raise CorruptCheckpointError(f"checkpoint {str(path)!r} cannot be read: {exc}") from None
    if actual != expected:
        raise CorruptCheckpointError(
            f"checkpoint {str(path)!r} does not match the checksum recorded when it was written (corrupted)"
        )


def load(path: str | os.PathLike) -> dict[str, Any]:
    """Read a checkpoint; a missing or unreadable file raises with a message naming it."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(
            f"checkpoint {str(path)!r} does not exist (give checkpoint=PATH to a .pt file)"
        )
    try:
        return torch.load(path, map_location="cpu", weights_only=False)
    except Exception as exc:
        raise ValueError(f"checkpoint {str(path)!r} cannot be read: {type(exc).__name__}: {exc}") from None


def save_half(path: str | os.PathLike, policy: StudentPolicy, half: bool = True) -> None:
    """Write only the policy, its float weights in half precision (for shipping; 7 MB for K = 6),
    or as they are with ``half=False`` (14 MB)."""
    buf = io.BytesIO()
    state = {k: v.half() if half and v.is_floating_point() else v for k, v in policy.state_dict().items()}
    torch.save({"policy_config": dataclasses.asdict(policy.config), "state_dict": state}, buf)
    atomic_write_bytes(Path(path), buf.getvalue())


def load_policy(path: str | os.PathLike | None = None) -> StudentPolicy:
    """The policy stored in a checkpoint or a ``policy.pt`` (default: :data:`PRETRAINED`), in
    float32 eval mode."""
    if path is None:
        if not PRETRAINED.is_file():
            raise FileNotFoundError(f"the shipped policy {str(PRETRAINED)!r} is missing; pass a checkpoint")
        path = PRETRAINED
    data = load(path)
    if "policy_config" not in data or "state_dict" not in data:
        raise ValueError(f"{str(path)!r} is not a primer policy checkpoint (no policy_config/state_dict)")
    policy = StudentPolicy(PolicyConfig(**data["policy_config"]))
    policy.load_state_dict({k: v.float() for k, v in data["state_dict"].items()})
    return policy.eval()


def ship(
    policy_path: str | os.PathLike, note: str = "", target: Path | None = None, half: bool = True
) -> Path:
    """Replace the shipped policy (``target`` :data:`PRETRAINED`, the default) or the shipped
    companion (:data:`PRETRAINED_COMPANION`) with ``policy_path``, in half precision unless
    ``half=False``, and record its origin beside it. Half precision changes the flights (the
    student's closed loop turns on small differences): ship the weights that were measured."""
    import json
    import time

    target = PRETRAINED if target is None else target
    if target not in (PRETRAINED, PRETRAINED_COMPANION):
        raise ValueError(f"target must be PRETRAINED or PRETRAINED_COMPANION, got {str(target)!r}")
    policy = load_policy(policy_path)
    save_half(target, policy, half)
    info = {
        "source": str(policy_path),
        "precision": "float16" if half else "float32",
        "shipped": time.strftime("%Y-%m-%d %H:%M:%S"),
        "sha256": sha256(target.read_bytes()),
        "policy_config": dataclasses.asdict(policy.config),
        "note": note,
    }
    atomic_write_bytes(target.with_suffix(".json"), (json.dumps(info, indent=1) + "\n").encode())
    return target


def main(argv: list[str] | None = None) -> None:
    """``python -m primer_il.checkpoint [--companion] [--fp32] POLICY.pt [NOTE]``: :func:`ship`."""
    import argparse

    parser = argparse.ArgumentParser(
        prog="python -m primer_il.checkpoint",
        description="Ship a trained policy as the package's default policy, or with --companion as "
        "the shipped planner's companion network, with its origin recorded beside it.",
    )
    parser.add_argument("policy", help="the checkpoint to ship (a run's policy.pt or refit.pt)")
    parser.add_argument("note", nargs="?", default="", help="where it came from, in a few words")
    parser.add_argument("--companion", action="store_true", help="replace the companion, not the policy")
    parser.add_argument("--fp32", action="store_true", help="keep float32 weights (default: half precision)")
    args = parser.parse_args(argv)
    target = PRETRAINED_COMPANION if args.companion else PRETRAINED
    print(f"shipped {ship(args.policy, args.note, target, not args.fp32)}")


if __name__ == "__main__":
    main()
