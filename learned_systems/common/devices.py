"""Where networks run: one name for a torch device on every command line."""

from __future__ import annotations

import argparse

import torch
from torch import nn


def resolve_device(device: str) -> torch.device:
    """'auto' (CUDA when available, else the CPU), 'cpu', 'cuda' or 'cuda:N'; ValueError
    for another name, or for CUDA on a machine without it."""
    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    try:
        resolved = torch.device(device)
    except (RuntimeError, TypeError):
        resolved = None
    if resolved is None or resolved.type not in ("cpu", "cuda"):
        raise ValueError(f"unknown device {device!r}: use auto, cpu or cuda")
    if resolved.type == "cuda" and not torch.cuda.is_available():
        raise ValueError(f"device {device!r} asked for, but this machine has no CUDA")
    return resolved


def device_argument(text: str) -> str:
    """An argparse type for --device: the name, checked by `resolve_device`."""
    try:
        resolve_device(text)
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None
    return text


def add_device_argument(parser: argparse.ArgumentParser, default: str = "auto") -> None:
    """The --device flag, the same in every script that runs a network."""
    parser.add_argument(
        "--device",
        type=device_argument,
        default=default,
        help=f"where the networks run: auto (CUDA if available), cpu, cuda (default: {default})",
    )


def module_device(module: nn.Module) -> torch.device:
    """The device of a module's first parameter or buffer (the CPU for one with none)."""
    for tensor in (*module.parameters(), *module.buffers()):
        return tensor.device
    return torch.device("cpu")


def on_device(batch: dict, device: torch.device) -> dict:
    """The batch with its tensors on `device` (its other values as they are)."""
    return {k: v.to(device) if torch.is_tensor(v) else v for k, v in batch.items()}
