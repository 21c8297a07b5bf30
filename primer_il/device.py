"""Which torch device a setting names: ``auto`` (a GPU when torch sees one), ``cpu`` or ``cuda``."""

from __future__ import annotations

import torch

DEVICES = ("auto", "cpu", "cuda")


def resolve_device(setting: str, what: str = "device") -> torch.device:
    """The device ``setting`` names; ``cuda`` without a GPU that torch sees raises ``ValueError``
    naming ``what`` (the setting's key), rather than failing later inside torch."""
    if setting not in DEVICES:
        raise ValueError(f"{what} must be one of {DEVICES}, got {setting!r}")
    if setting == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if setting == "cuda" and not torch.cuda.is_available():
        raise ValueError(
            f"{what}=cuda, but torch sees no GPU (torch.cuda.is_available() is False: a CPU build of "
            f"torch {torch.__version__}, or no driver); use {what}=auto or {what}=cpu"
        )
    return torch.device(setting)


def describe(device: torch.device) -> str:
    """One line for the log: the device and, for a GPU, its name."""
    if device.type == "cuda":
        return f"cuda ({torch.cuda.get_device_name(device)})"
    return "cpu"
