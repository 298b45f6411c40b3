"""Data-generation throughput (`scripts/bench.py`'s generation section)."""

from __future__ import annotations

import tempfile
import time

from diagrams.data.common import DatasetConfig
from diagrams.data.generation import generate_dataset


def generation_rate(scenario: str, frames: int, workers: int) -> float:
    """Frames per second generating a fresh data set of `frames` 320x240 frames."""
    config = DatasetConfig(
        scenario=scenario, frames_per_sequence=30 if "boxes" in scenario else 150
    )
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        meta = generate_dataset(config, out, frames, workers=workers, progress=False)
        return meta.num_frames / (time.perf_counter() - start)
