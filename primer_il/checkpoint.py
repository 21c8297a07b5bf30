"""Checkpoints (policy, optimizer, progress) written atomically, and policy loading."""

from __future__ import annotations

import dataclasses
import io
import os
from pathlib import Path
from typing import Any

import torch

from primer_il.dataset import atomic_write_bytes
from primer_il.policy import PolicyConfig, StudentPolicy


def save(path: str | os.PathLike, policy: StudentPolicy, **extra: Any) -> None:
    """Write the policy (its config and weights) and ``extra`` entries to ``path`` atomically."""
    buf = io.BytesIO()
    payload = {
        "policy_config": dataclasses.asdict(policy.config),
        "state_dict": policy.state_dict(),
        **extra,
    }
    torch.save(payload, buf)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(path, buf.getvalue())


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


def load_policy(path: str | os.PathLike) -> StudentPolicy:
    """The policy stored in a checkpoint or a final ``policy.pt``, in float32 eval mode."""
    data = load(path)
    if "policy_config" not in data or "state_dict" not in data:
        raise ValueError(f"{str(path)!r} is not a primer policy checkpoint (no policy_config/state_dict)")
    policy = StudentPolicy(PolicyConfig(**data["policy_config"]))
    policy.load_state_dict({k: v.float() for k, v in data["state_dict"].items()})
    return policy.eval()
