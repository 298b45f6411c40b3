"""Generating a data set: its sequences rendered by the scenario's generator
(`diagrams.data.baxter`, `diagrams.data.boxes`, `diagrams.cartpole.data`), shard by
shard, in this process or in parallel Ray workers (`diagrams.cluster`: a local Ray, or a
cluster's nodes; the shards are written by this process, so the nodes need no shared disk).

Sequences are independent: sequence i is generated from the seed sequence (seed, i), so a
data set is deterministic for its seed whatever the number of workers, an interrupted
run resumes by generating only the missing shards, and a worker that dies is restarted and
its sequence generated again.
"""

from __future__ import annotations

import dataclasses as dc
import time
import warnings
from pathlib import Path

import numpy as np
from tqdm import tqdm

from diagrams.cartpole.data import CartPoleGenerator
from diagrams.cluster import connect
from diagrams.data.baxter import BaxterGenerator
from diagrams.data.boxes import BoxGenerator
from diagrams.data.common import DatasetConfig, split_of
from diagrams.data.format import (
    DatasetError,
    DatasetMeta,
    SequenceEntry,
    encode_shard,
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


def encoded_sequence(generator, index: int) -> tuple[int, int, bytes]:
    """Sequence `index` of `generator`'s data set: (index, frames, shard contents)."""
    arrays = generator.sequence(index)
    return index, len(arrays["times"]), encode_shard(arrays)


class SequenceWorker:
    """Generates sequences of one data set (its generator built once): a Ray actor in
    `RaySequences`."""

    def __init__(self, config: DatasetConfig):
        self.generator = make_generator(config)

    def sequence(self, index: int) -> tuple[int, int, bytes]:
        return encoded_sequence(self.generator, index)


class RaySequences:
    """`workers` SequenceWorkers on Ray, each on one CPU. A worker process that dies is
    restarted and its sequence generated again (Ray's actor restarts and task retries);
    an exception raised by a generator is raised here."""

    def __init__(self, config: DatasetConfig, workers: int, address: str | None = None):
        import ray
        from ray.util import ActorPool

        connect(address, workers)
        remote = ray.remote(num_cpus=1, max_restarts=-1, max_task_retries=-1)(SequenceWorker)
        self.actors = [remote.remote(config) for _ in range(workers)]
        self.pool = ActorPool(self.actors)

    def map(self, indices: list[int]):
        """Yields encoded_sequence's results for `indices` as they finish."""
        return self.pool.map_unordered(lambda actor, index: actor.sequence.remote(index), indices)

    def close(self) -> None:
        import ray

        for actor in self.actors:
            ray.kill(actor)


def generate_dataset(
    config: DatasetConfig,
    out: str | Path,
    frames: int,
    workers: int = 1,
    progress: bool = True,
    ray_address: str | None = None,
) -> DatasetMeta:
    """Generates (or resumes, or extends) a data set of at least `frames` frames in `out`.

    Sequences 0, 1, 2, ... are added in batches until the frames suffice (object scenes
    end early when an object leaves the table, so their count is not known in advance).
    An existing meta.json must have the same settings, else DatasetError; its shards are
    kept and only missing ones are generated: in this process with `workers = 1`, else by
    `workers` Ray workers (`RaySequences`; on the cluster at `ray_address`, if given)."""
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

    def record(index, n, data):
        """Writes a shard (`encode_shard`'s contents) and adds it; meta.json is rewritten
        at most every META_WRITE_S (each rewrite is O(sequences): rewriting it per shard
        made 25K sequences 5x slower), so a run cut short regenerates the shards of its
        last seconds."""
        nonlocal last_write
        file = f"shards/seq_{index:05d}.npz"
        digest = write_shard(out / file, data)
        meta.sequences.append(SequenceEntry(index, file, n, split_of(config.seed, index), digest))
        if time.monotonic() - last_write > META_WRITE_S:
            save_meta()
            last_write = time.monotonic()
        bar.update(min(n, max(frames - bar.n, 0)))

    parallel = None
    try:
        while meta.num_frames < frames:
            done = {s.index for s in meta.sequences}
            mean = meta.num_frames / len(done) if done else config.frames_per_sequence
            wanted = len(done) + int(np.ceil((frames - meta.num_frames) / max(mean, 1.0)))
            indices = [i for i in range(wanted) if i not in done]
            if workers <= 1:
                results = (encoded_sequence(generator, i) for i in indices)
            else:
                if parallel is None:
                    parallel = RaySequences(config, workers, ray_address)
                results = parallel.map(indices)
            for result in results:
                record(*result)
    finally:
        if parallel is not None:
            parallel.close()
        save_meta()
        bar.close()
    return meta
