"""One --device for every script: names resolved, refused, and tensors moved."""

import argparse

import pytest
import torch
from torch import nn

from learned_systems.common.devices import (
    device_argument,
    module_device,
    on_device,
    resolve_device,
)


def test_device_names_resolve_or_are_refused_with_the_reason():
    assert resolve_device("cpu") == torch.device("cpu")
    assert resolve_device("auto").type == ("cuda" if torch.cuda.is_available() else "cpu")
    for name, reason in (("tpu", "unknown device"), ("cuda:x", "unknown device")):
        with pytest.raises(argparse.ArgumentTypeError, match=reason):
            device_argument(name)
    if not torch.cuda.is_available():
        with pytest.raises(ValueError, match="has no CUDA"):
            resolve_device("cuda")


def test_a_module_runs_where_its_weights_are_and_batches_follow():
    assert module_device(nn.Linear(2, 3)) == torch.device("cpu")
    assert module_device(nn.Identity()) == torch.device("cpu")  # no weights: the CPU
    batch = on_device({"cloud": torch.zeros(2, 3), "name": "pair"}, torch.device("cpu"))
    assert batch["cloud"].device == torch.device("cpu") and batch["name"] == "pair"
