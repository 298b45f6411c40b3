"""torch Datasets over structdyn's data sets (see `diagrams.data.format`).

`FlowPairs` serves training pairs (frame t, frame t + k) of one split:

    cloud        (3, h, w) float32  organized cloud at t, camera frame, m (invalid = 0)
    next_cloud   (3, h, w)          the cloud at t + k
    control      (U,)               Baxter: the mean joint-velocity command over [t, t + k)
                                    (= (q[t+k] − q[t]) / (k dt) for kinematic data, rad/s);
                                    boxes: ball pose and force at t (camera frame)
    flow         (3, h, w)          training target: 3D motion of each point of `cloud`
    true_flow    (3, h, w)          the exact flow (differs from `flow` under association noise)
    visible      (h, w) bool        the point is seen at t + k (not occluded, in the image)
    joint_angles (J,)               rad at t (for the "+JA" variants)
    next_joint_angles (J,)          rad at t + k
    labels       (h, w) int64       link label of each pixel at t (0 = background)

at any resolution (h, w) = (H/s, W/s) for an integer s (pixels subsampled, so points stay
exact), with the noise models of thesis Tables 2.2 and 2.3 as options.
"""

from __future__ import annotations

from collections import OrderedDict
from pathlib import Path

import numpy as np
import torch
from pydrake.systems.sensors import CameraInfo

from diagrams.data.format import DatasetError, depth_from_storage, read_meta, read_shard
from diagrams.sim.ground_truth import rigid_flow, visibility
from diagrams.sim.sensors import (
    DEPTH_NOISE,
    depth_to_organized_cloud,
    float32_rays,
    noisy_depth,
    subsampled_center,
)

ASSOCIATION_NOISE = {"9x9": (9, 0.10), "15x15": (15, 0.20)}
"""Thesis Table 2.3: re-associate within an m x m window if depths differ by <= gate (m)."""


class FlowPairs(torch.utils.data.Dataset):
    def __init__(
        self,
        directory: str | Path,
        split: str = "train",
        k: int | None = None,
        resolution: tuple[int, int] | None = None,
        depth_noise: str | None = None,
        association_noise: str | None = None,
        seed: int = 0,
        cached_shards: int = 4,
    ):
        self.directory = Path(directory)
        self.meta = read_meta(self.directory)
        self.k = self.meta.k if k is None else k
        if split not in ("train", "val", "test", "all"):
            raise DatasetError(f"split must be train, val, test or all, not {split!r}")
        height, width = self.meta.height, self.meta.width
        h, w = resolution or (height, width)
        if height % h or width % w or height // h != width // w:
            raise DatasetError(
                f"resolution {h}x{w} does not divide the stored {height}x{width} evenly"
            )
        self.stride = height // h
        self.resolution = (h, w)
        for name, table in (("depth_noise", DEPTH_NOISE), ("association_noise", ASSOCIATION_NOISE)):
            value = depth_noise if name == "depth_noise" else association_noise
            if value is not None and value not in table:
                raise DatasetError(f"{name} must be one of {sorted(table)} or None, not {value!r}")
        self.depth_noise, self.association_noise, self.seed = depth_noise, association_noise, seed
        self.sequences = [s for s in self.meta.sequences if split == "all" or s.split == split]
        self.index = [
            (i, t) for i, s in enumerate(self.sequences) for t in range(max(s.frames - self.k, 0))
        ]
        self.body_labels = np.array(self.meta.body_labels, dtype=np.int64)
        i = self.meta.intrinsics
        self.full_info = CameraInfo(width, height, i["fx"], i["fy"], i["cx"], i["cy"])
        self._cache: OrderedDict[int, dict] = OrderedDict()
        self._cached = cached_shards

    @property
    def camera_info(self) -> CameraInfo:
        """The intrinsics of the served (subsampled) images, Drake's pixel convention."""
        s, i = self.stride, self.meta.intrinsics
        h, w = self.resolution
        center_x, center_y = subsampled_center(i["cx"], s), subsampled_center(i["cy"], s)
        return CameraInfo(w, h, i["fx"] / s, i["fy"] / s, center_x, center_y)

    @property
    def cloud_rays(self) -> np.ndarray:
        """(2, h, w) float32, read-only: the (x/z, y/z) of each served pixel, the factors
        by which `depth_to_organized_cloud` turns its depth into the cloud's x and y."""
        return float32_rays(self.full_info)[:, :: self.stride, :: self.stride]

    def __len__(self) -> int:
        return len(self.index)

    def shard(self, i: int) -> dict:
        """The arrays of sequence i of this split (cached, checked against meta.json)."""
        if i not in self._cache:
            entry = self.sequences[i]
            self._cache[i] = read_shard(self.directory / entry.file, self.meta, entry)
            while len(self._cache) > self._cached:
                self._cache.popitem(last=False)
        self._cache.move_to_end(i)
        return self._cache[i]

    def __getitem__(self, item: int) -> dict[str, torch.Tensor]:
        if not 0 <= item < len(self):
            raise IndexError(item)
        shard_index, t = self.index[item]
        shard = self.shard(shard_index)
        tk = t + self.k
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, shard_index, t]))
        s = self.stride
        depth_t = depth_from_storage(shard["depth"][t])
        depth_tk = depth_from_storage(shard["depth"][tk])
        bodies_t = shard["bodies"][t, ::s, ::s].astype(np.int64)
        exact_t = depth_to_organized_cloud(depth_t, self.full_info)[:, ::s, ::s]
        flow = rigid_flow(exact_t, bodies_t, shard["X_CB"][t], shard["X_CB"][tk])
        visible = visibility(
            exact_t, bodies_t, flow, depth_tk, shard["bodies"][tk].astype(np.int64), self.full_info
        )
        noisy_flow = (
            self._associate(flow, depth_t[::s, ::s], rng) if self.association_noise else flow
        )
        cloud_t = self._noisy(depth_t, rng)[:, ::s, ::s]
        cloud_tk = self._noisy(depth_tk, rng)[:, ::s, ::s]
        commands = shard["commands"]
        control = commands[t] if self.meta.kind != "baxter" else commands[t:tk].mean(axis=0)
        return {
            "cloud": torch.from_numpy(np.ascontiguousarray(cloud_t)),
            "next_cloud": torch.from_numpy(np.ascontiguousarray(cloud_tk)),
            "control": torch.from_numpy(control.astype(np.float32)),
            "flow": torch.from_numpy(np.ascontiguousarray(noisy_flow)),
            "true_flow": torch.from_numpy(flow),
            "visible": torch.from_numpy(visible),
            "joint_angles": torch.from_numpy(shard["joint_positions"][t].astype(np.float32)),
            "next_joint_angles": torch.from_numpy(shard["joint_positions"][tk].astype(np.float32)),
            "labels": torch.from_numpy(self.body_labels[bodies_t]),
        }

    def _noisy(self, depth: np.ndarray, rng) -> np.ndarray:
        """The organized cloud of `depth` with the configured depth noise (full size)."""
        if self.depth_noise is not None:
            depth = noisy_depth(depth, self.depth_noise, rng)
        return depth_to_organized_cloud(depth, self.full_info)

    def _associate(self, flow: np.ndarray, depth: np.ndarray, rng) -> np.ndarray:
        """Flow targets from spurious data associations: each valid pixel takes the flow of
        a random pixel of its window whose depth is within the gate (else keeps its own).
        The window is in served pixels."""
        window, gate = ASSOCIATION_NOISE[self.association_noise]
        height, width = depth.shape
        half = window // 2
        v, u = np.mgrid[0:height, 0:width]
        dv = rng.integers(-half, half + 1, size=(height, width))
        du = rng.integers(-half, half + 1, size=(height, width))
        vq, uq = np.clip(v + dv, 0, height - 1), np.clip(u + du, 0, width - 1)
        accept = (depth > 0) & (depth[vq, uq] > 0) & (np.abs(depth[vq, uq] - depth) <= gate)
        return np.where(accept[None], flow[:, vq, uq], flow)


class Sequences(torch.utils.data.Dataset):
    """Whole motion sequences of one split, for multi-step training (Dynamics-Nets):

        clouds    (T, 3, H, W) float32  organized clouds, camera frame, m (invalid = 0)
        controls  (T, U)                control t moves frame t to t + 1
        flows     (T, 3, H, W)          where each point of frame `anchor` is at frame t,
                                        minus where it is at `anchor` (the multi-step data
                                        association, exact, from the bodies' poses)
        joints    (T, J)                the true joint positions (for evaluation only)
        labels    (H, W) int64          link labels of frame `anchor`

    Sequences are served whole (every shard must have the same number of frames).
    `directory` may name several data sets of one scene and camera (`SHARED_FIELDS`
    equal): their sequences of the split are served one set after the other, as one."""

    SHARED_FIELDS = ("kind", "width", "height", "intrinsics", "body_labels", "control_names")
    """What data sets served together must agree on."""

    def __init__(
        self, directory: str | Path | list[str | Path], split: str = "train", anchor: int = 1
    ):
        directories = [directory] if isinstance(directory, (str, Path)) else list(directory)
        if not directories:
            raise DatasetError("no data set given")
        if split not in ("train", "val", "test", "all"):
            raise DatasetError(f"split must be train, val, test or all, not {split!r}")
        self.directories = [Path(d) for d in directories]
        metas = [read_meta(d) for d in self.directories]
        self.meta = metas[0]
        for other, meta in zip(self.directories[1:], metas[1:], strict=True):
            differing = [f for f in self.SHARED_FIELDS if getattr(meta, f) != getattr(self.meta, f)]
            if differing:
                raise DatasetError(
                    f"{other} differs from {self.directories[0]} in {', '.join(differing)}: "
                    "they cannot be served as one"
                )
        self._sources = [
            (d, meta, s)
            for d, meta in zip(self.directories, metas, strict=True)
            for s in meta.sequences
            if split == "all" or s.split == split
        ]
        self.sequences = [s for _, _, s in self._sources]
        names = ", ".join(str(d) for d in self.directories)
        if not self.sequences:
            raise DatasetError(f"{names} has no {split} sequences")
        lengths = {s.frames for s in self.sequences}
        if len(lengths) != 1:
            raise DatasetError(f"sequences differ in length ({sorted(lengths)}): cannot batch")
        self.frames = lengths.pop()
        if not 0 <= anchor < self.frames:
            raise DatasetError(f"anchor frame {anchor} is outside the {self.frames} frames")
        self.anchor = anchor
        i = self.meta.intrinsics
        self.info = CameraInfo(
            self.meta.width, self.meta.height, i["fx"], i["fy"], i["cx"], i["cy"]
        )
        self.body_labels = np.array(self.meta.body_labels, dtype=np.int64)

    def __len__(self) -> int:
        return len(self.sequences)

    def __getitem__(self, item: int) -> dict[str, torch.Tensor]:
        directory, meta, entry = self._sources[item]
        shard = read_shard(directory / entry.file, meta, entry)
        clouds = np.stack(
            [depth_to_organized_cloud(depth_from_storage(d), self.info) for d in shard["depth"]]
        )
        a = self.anchor
        bodies = shard["bodies"][a].astype(np.int64)
        flows = np.stack(
            [rigid_flow(clouds[a], bodies, shard["X_CB"][a], X) for X in shard["X_CB"]]
        )
        return {
            "clouds": torch.from_numpy(clouds.astype(np.float32)),
            "controls": torch.from_numpy(shard["commands"].astype(np.float32)),
            "flows": torch.from_numpy(flows.astype(np.float32)),
            "joints": torch.from_numpy(shard["joint_positions"].astype(np.float32)),
            "labels": torch.from_numpy(self.body_labels[bodies]),
        }
