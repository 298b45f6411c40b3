"""Generating a data set: its sequences rendered by the scenario's generator
(`diagrams.data.baxter`, `diagrams.data.boxes`, `diagrams.cartpole.data`), in parallel
workers, shard by shard.

Sequences are independent: sequence i is generated from the seed sequence (seed, i), so a
data set is deterministic for its seed whatever the number of workers, and an interrupted
run resumes by generating only the missing shards.
"""

from __future__ import annotations

import dataclasses as dc
import multiprocessing
import time
import warnings
from pathlib import Path

import numpy as np
from tqdm import tqdm

from diagrams.cartpole.data import CartPoleGenerator
from diagrams.data.baxter import BaxterGenerator
from diagrams.data.boxes import BoxGenerator
from diagrams.data.common import DatasetConfig, split_of
from diagrams.data.format import (
    DatasetError,
    DatasetMeta,
    SequenceEntry,
    read_meta,
    shard_intact,
    write_meta,
    write_shard,
)

META_WRITE_S = 2.0
"""s between rewrites of meta.json while generating."""


def make_generator(config: DatasetConfig):
    config.validate()
    if config.scenario == "cartpole":
        return CartPoleGenerator(config)
    return BaxterGenerator(config) if config.scenario == "baxter" else BoxGenerator(config)


_WORKER = None


def _worker_init(config: DatasetConfig) -> None:
    global _WORKER
    _WORKER = make_generator(config)


def _worker_sequence(job: tuple[int, str]) -> tuple[int, int, str]:
    index, path = job
    arrays = _WORKER.sequence(index)
    digest = write_shard(Path(path), arrays)
    return index, len(arrays["times"]), digest


def generate_dataset(
    config: DatasetConfig, out: str | Path, frames: int, workers: int = 1, progress: bool = True
) -> DatasetMeta:
    """Generates (or resumes, or extends) a data set of at least `frames` frames in `out`.

    Sequences 0, 1, 2, ... are added in batches until the frames suffice (object scenes
    end early when an object leaves the table, so their count is not known in advance).
    An existing meta.json must have the same settings, else DatasetError; its shards are
    kept and only missing ones are generated, in `workers` processes."""
    config.validate()
    out = Path(out)
    (out / "shards").mkdir(parents=True, exist_ok=True)
    generator = make_generator(config)
    meta = generator.meta()
    if (out / "meta.json").exists():
        existing = read_meta(out)
        defaults = dc.asdict(DatasetConfig())  # for fields added after a set was written
        existing.generator = {
            k: defaults[k] for k in meta.generator if k not in existing.generator
        } | existing.generator
        for key, value in defaults.items():  # and nested ones (motion.joint_range)
            if isinstance(value, dict) and isinstance(existing.generator.get(key), dict):
                existing.generator[key] = value | existing.generator[key]
        if existing.settings() != meta.settings():
            changed = sorted(
                k for k in meta.settings() if meta.settings()[k] != existing.settings().get(k)
            )
            raise DatasetError(
                f"{out}/meta.json was written with other settings ({', '.join(changed)}); "
                "use another output folder"
            )
        meta.sequences = [s for s in existing.sequences if shard_intact(out / s.file, s)]
        lost = len(existing.sequences) - len(meta.sequences)
        if lost:
            warnings.warn(
                f"{out}: {lost} shard(s) missing or damaged; generating them again",
                stacklevel=2,
            )
    write_meta(out, meta)
    bar = tqdm(
        total=frames,
        initial=min(meta.num_frames, frames),
        unit="frame",
        disable=not progress,
        desc=f"generating {config.scenario}",
    )

    last_write = time.monotonic()

    def save_meta():
        meta.sequences.sort(key=lambda s: s.index)
        write_meta(out, meta)

    def record(index, n, digest):
        """Adds a written shard; meta.json is rewritten at most every META_WRITE_S (each
        rewrite is O(sequences): rewriting it per shard made 25K sequences 5x slower), so
        a run cut short regenerates the shards of its last seconds."""
        nonlocal last_write
        file = f"shards/seq_{index:05d}.npz"
        meta.sequences.append(SequenceEntry(index, file, n, split_of(config.seed, index), digest))
        if time.monotonic() - last_write > META_WRITE_S:
            save_meta()
            last_write = time.monotonic()
        bar.update(min(n, max(frames - bar.n, 0)))

    pool = None
    try:
        while meta.num_frames < frames:
            done = {s.index for s in meta.sequences}
            mean = meta.num_frames / len(done) if done else config.frames_per_sequence
            wanted = len(done) + int(np.ceil((frames - meta.num_frames) / max(mean, 1.0)))
            jobs = [
                (i, str(out / "shards" / f"seq_{i:05d}.npz"))
                for i in range(wanted)
                if i not in done
            ]
            if workers <= 1:
                for index, path in jobs:
                    arrays = generator.sequence(index)
                    record(index, len(arrays["times"]), write_shard(Path(path), arrays))
                continue
            if pool is None:
                context = multiprocessing.get_context("spawn")
                pool = context.Pool(workers, initializer=_worker_init, initargs=(config,))
            for result in pool.imap_unordered(_worker_sequence, jobs):
                record(*result)
    finally:
        if pool is not None:
            pool.close()
            pool.join()
        save_meta()
        bar.close()
    return meta
