"""The on-disk format of structdyn's data sets (format version 1).

    DIR/meta.json              everything needed to interpret the shards (see DatasetMeta)
    DIR/shards/seq_NNNNN.npz   one motion sequence each: a zip (stored, deflate level 1)
                               of .npy arrays, written deterministically (fixed timestamps)

Arrays of a shard with N frames, image H x W, B bodies, J joints, U controls:

    depth            uint16 (N, H, W)   0.1 mm units; 0 = no return; metres = value / 1e4
    bodies           uint8  (N, H, W)   index of the body each pixel sees (0 = none/world)
    X_CB             float64 (N, B, 4, 4)  every body's pose in the camera frame
    joint_positions  float64 (N, J)     rad (Baxter) — empty for object scenes
    joint_velocities float64 (N, J)     rad/s
    commands         float64 (N, U)     the control applied from frame n to frame n + 1
    times            float64 (N,)       s since the sequence start

Link labels are `meta.body_labels[bodies]`. Pairs (n, n + k) never cross shards, so a
split by shard is a split by motion sequence.
"""

from __future__ import annotations

import dataclasses as dc
import hashlib
import io
import json
import zipfile
from pathlib import Path

import numpy as np

FORMAT_VERSION = 1
DEPTH_SCALE = 1e4  # stored units per metre (0.1 mm)
SHARD_ARRAYS = {
    "depth": np.uint16,
    "bodies": np.uint8,
    "X_CB": np.float64,
    "joint_positions": np.float64,
    "joint_velocities": np.float64,
    "commands": np.float64,
    "times": np.float64,
}


class DatasetError(ValueError):
    """A data set that cannot be read or extended; the message names the file."""


@dc.dataclass
class SequenceEntry:
    index: int
    file: str
    frames: int
    split: str
    sha256: str


@dc.dataclass
class DatasetMeta:
    format_version: int
    kind: str
    generator: dict
    seed: int
    fps: float
    k: int
    width: int
    height: int
    intrinsics: dict
    """fx, fy, cx, cy in Drake's convention (pixel (v, u) centred at (u + 0.5, v + 0.5))."""
    joint_names: list[str]
    control_names: list[str]
    body_names: list[str]
    body_labels: list[int]
    label_names: dict[str, list[str]]
    sequences: list[SequenceEntry] = dc.field(default_factory=list)

    @property
    def num_frames(self) -> int:
        return sum(s.frames for s in self.sequences)

    @property
    def num_pairs(self) -> int:
        return sum(max(s.frames - self.k, 0) for s in self.sequences)

    def settings(self) -> dict:
        """What must match for a resumed or extended run to fit this data set."""
        d = dc.asdict(self)
        d.pop("sequences")
        return json.loads(json.dumps(d))  # as stored: tuples become lists


def write_meta(directory: Path, meta: DatasetMeta) -> None:
    """Writes meta.json atomically."""
    path = directory / "meta.json"
    temporary = path.with_suffix(".json.tmp")
    temporary.write_text(json.dumps(dc.asdict(meta), indent=1) + "\n")
    temporary.replace(path)


def read_meta(directory: str | Path) -> DatasetMeta:
    path = Path(directory) / "meta.json"
    if not path.exists():
        raise DatasetError(f"{str(path)!r} does not exist: not a structdyn data set")
    try:
        raw = json.loads(path.read_text())
        version = raw.get("format_version")
        if version != FORMAT_VERSION:
            raise DatasetError(
                f"{str(path)!r} has format version {version}; this code reads {FORMAT_VERSION}"
            )
        raw["sequences"] = [SequenceEntry(**s) for s in raw.get("sequences", [])]
        return DatasetMeta(**raw)
    except (json.JSONDecodeError, TypeError) as error:
        raise DatasetError(f"{str(path)!r} is not a valid meta.json: {error}") from error


def encode_shard(arrays: dict[str, np.ndarray]) -> bytes:
    """A shard's file contents, byte-deterministic for its arrays."""
    missing = set(SHARD_ARRAYS) - set(arrays)
    if missing:
        raise ValueError(f"shard arrays missing: {sorted(missing)}")
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for name, dtype in SHARD_ARRAYS.items():
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            compressible = name in ("depth", "bodies")
            info.compress_type = zipfile.ZIP_DEFLATED if compressible else zipfile.ZIP_STORED
            array = io.BytesIO()
            np.lib.format.write_array(array, np.ascontiguousarray(arrays[name], dtype=dtype))
            archive.writestr(info, array.getvalue(), compresslevel=1)
    return buffer.getvalue()


def write_shard(path: Path, data: bytes) -> str:
    """Writes a shard's contents (`encode_shard`) atomically; returns their sha256."""
    temporary = path.with_suffix(".tmp")
    temporary.write_bytes(data)
    temporary.replace(path)
    return hashlib.sha256(data).hexdigest()


def shard_intact(path: Path, entry: SequenceEntry) -> bool:
    """Whether the shard file exists with the checksum meta.json records for it."""
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest() == entry.sha256
    except OSError:
        return False


def read_shard(path: Path, meta: DatasetMeta, entry: SequenceEntry | None = None) -> dict:
    """Reads and checks a shard against the meta data (shapes, dtypes, and the checksum
    when `entry` is given); raises DatasetError naming the file on any mismatch."""
    try:
        data = path.read_bytes()
    except OSError as error:
        raise DatasetError(f"cannot read shard {str(path)!r}: {error}") from error
    if entry is not None and hashlib.sha256(data).hexdigest() != entry.sha256:
        raise DatasetError(
            f"shard {str(path)!r} is corrupted (its checksum differs from meta.json)"
        )
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as archive:
            arrays = {
                name: np.lib.format.read_array(io.BytesIO(archive.read(f"{name}.npy")))
                for name in SHARD_ARRAYS
            }
    except (zipfile.BadZipFile, KeyError, ValueError, EOFError) as error:
        raise DatasetError(f"shard {str(path)!r} is truncated or corrupted: {error}") from error
    n = len(arrays["times"])
    expected = {
        "depth": (n, meta.height, meta.width),
        "bodies": (n, meta.height, meta.width),
        "X_CB": (n, len(meta.body_names), 4, 4),
        "joint_positions": (n, len(meta.joint_names)),
        "joint_velocities": (n, len(meta.joint_names)),
        "commands": (n, len(meta.control_names)),
    }
    for name, shape in expected.items():
        if arrays[name].shape != shape or arrays[name].dtype != SHARD_ARRAYS[name]:
            raise DatasetError(
                f"shard {str(path)!r}: {name} is {arrays[name].dtype}{arrays[name].shape}, "
                f"meta.json says {np.dtype(SHARD_ARRAYS[name])}{shape}"
            )
    if entry is not None and n != entry.frames:
        raise DatasetError(f"shard {str(path)!r} has {n} frames, meta.json says {entry.frames}")
    return arrays


def depth_to_storage(depth: np.ndarray) -> np.ndarray:
    """Metres (inf/nan/<= 0 = no return) -> uint16 in 0.1 mm (0 = no return)."""
    valid = np.isfinite(depth) & (depth > 0) & (depth < 65535 / DEPTH_SCALE)
    return np.where(valid, np.round(np.where(valid, depth, 0) * DEPTH_SCALE), 0).astype(np.uint16)


def depth_from_storage(stored: np.ndarray) -> np.ndarray:
    """uint16 0.1 mm -> float32 metres (0 = no return), exact to 0.05 mm."""
    return (stored.astype(np.float64) / DEPTH_SCALE).astype(np.float32)
