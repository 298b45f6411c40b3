"""Camera post-processing systems: organized point clouds and per-link label images.

Conventions: an organized point cloud is a float32 array (3, H, W) in the camera frame C
(x right, y down, z forward), metres, with invalid pixels (no return, too near or too far)
set to 0. A pixel (row v, column u) is centred at image coordinates (u + 0.5, v + 0.5), the
convention of Drake's CameraInfo, so its ray is ((u + 0.5 - cx) / fx, (v + 0.5 - cy) / fy, 1).
"""

from __future__ import annotations

import copy
import functools

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import RenderLabel
from pydrake.systems.framework import LeafSystem
from pydrake.systems.sensors import CameraConfig, CameraInfo, ImageDepth32F, ImageLabel16I

# Drake reserves the largest RenderLabel values (empty, do-not-render, don't-care,
# unspecified); every label at or above the smallest of them is background.
FIRST_RESERVED_LABEL = min(
    int(label)
    for label in (
        RenderLabel.kEmpty,
        RenderLabel.kDoNotRender,
        RenderLabel.kDontCare,
        RenderLabel.kUnspecified,
    )
)


DEPTH_NOISE = {"scaled": ("scaled", 0.0075), "unscaled": ("unscaled", 0.015)}
"""Thesis Table 2.2: σ = 0.75 cm times the depth in metres, or a flat σ = 1.5 cm."""


def noisy_depth(depth: np.ndarray, kind: str, rng: np.random.Generator) -> np.ndarray:
    """`depth` (m) plus Gaussian noise of DEPTH_NOISE[kind]; invalid pixels (no return: 0
    or inf) stay as they are and valid ones stay >= 1 mm."""
    if kind not in DEPTH_NOISE:
        raise ValueError(f"depth noise must be one of {sorted(DEPTH_NOISE)}, not {kind!r}")
    law, sigma = DEPTH_NOISE[kind]
    valid = np.isfinite(depth) & (depth > 0)
    scale = sigma * np.where(valid, depth, 0.0) if law == "scaled" else sigma
    noise = rng.normal(size=depth.shape).astype(np.float32) * scale
    return np.where(valid, np.maximum(np.where(valid, depth, 0.0) + noise, 1e-3), depth).astype(
        np.float32
    )


def subsampled_center(center: float, stride: int) -> float:
    """The principal point (pixels) of an image of every `stride`-th pixel of one with the
    principal point `center`: its pixel j is pixel stride·j, centred at stride·j + 0.5."""
    return (center - 0.5) / stride + 0.5


def subsampled_camera(config: CameraConfig, stride: int) -> CameraConfig:
    """The camera that renders every `stride`-th pixel of `config`'s image directly: 1/stride
    of its width, height and focal lengths, the same pose and clipping. Each of its pixels
    sees the ray of the pixel it replaces, so its cloud equals `config`'s subsampled (the
    renderer's edge pixels aside) at a fraction of the rendering time."""
    if stride < 1 or config.width % stride or config.height % stride:
        raise ValueError(
            f"stride {stride} does not divide the {config.width}x{config.height} camera evenly"
        )
    small = copy.copy(config)
    small.width, small.height = config.width // stride, config.height // stride
    small.focal = CameraConfig.FocalLength(x=config.focal_x() / stride, y=config.focal_y() / stride)
    cx, cy = config.principal_point()
    small.center_x, small.center_y = subsampled_center(cx, stride), subsampled_center(cy, stride)
    return small


def pixel_rays(info: CameraInfo) -> np.ndarray:
    """Ray directions (2, H, W) float64: (x/z, y/z) of each pixel centre, camera frame."""
    u = (np.arange(info.width()) + 0.5 - info.center_x()) / info.focal_x()
    v = (np.arange(info.height()) + 0.5 - info.center_y()) / info.focal_y()
    return np.stack(np.meshgrid(u, v, indexing="xy"))


@functools.lru_cache(maxsize=16)
def _float32_rays(width: int, height: int, fx: float, fy: float, cx: float, cy: float):
    """pixel_rays of a camera as float32, computed once per camera (read-only)."""
    rays = pixel_rays(CameraInfo(width, height, fx, fy, cx, cy)).astype(np.float32)
    rays.flags.writeable = False
    return rays


def float32_rays(info: CameraInfo) -> np.ndarray:
    """`pixel_rays` of a camera as float32, cached per camera and read-only: the factors
    by which `depth_to_organized_cloud` turns depth into the cloud's x and y."""
    return _float32_rays(
        info.width(),
        info.height(),
        info.focal_x(),
        info.focal_y(),
        info.center_x(),
        info.center_y(),
    )


def depth_to_organized_cloud(depth: np.ndarray, info: CameraInfo) -> np.ndarray:
    """Back-projects a depth image (H, W) or (H, W, 1), metres, into a (3, H, W) float32
    cloud in the camera frame; non-finite and non-positive depths give the point 0.
    In float32 with the rays cached per camera: 15-20x faster at 320x240 than in float64
    with the rays recomputed per call (on a 2-core CPU machine)."""
    h, w = info.height(), info.width()
    z = np.asarray(depth, dtype=np.float32).reshape(h, w)
    z = np.where(np.isfinite(z) & (z > 0), z, np.float32(0.0))
    rays = float32_rays(info)
    cloud = np.empty((3, h, w), np.float32)
    np.multiply(rays, z, out=cloud[:2])
    cloud[2] = z
    return cloud


class OrganizedPointCloud(LeafSystem):
    """depth_image (ImageDepth32F, m) -> point_cloud (numpy float32 (3, H, W), camera frame)."""

    def __init__(self, info: CameraInfo):
        super().__init__()
        self._info = info
        self._depth = self.DeclareAbstractInputPort(
            "depth_image", AbstractValue.Make(ImageDepth32F(info.width(), info.height()))
        )
        empty = np.zeros((3, info.height(), info.width()), np.float32)
        self.DeclareAbstractOutputPort(
            "point_cloud",
            lambda: AbstractValue.Make(empty.copy()),
            self._calc_cloud,
            prerequisites_of_calc={self._depth.ticket()},
        )

    @property
    def camera_info(self) -> CameraInfo:
        return self._info

    def _calc_cloud(self, context, output):
        depth = self._depth.Eval(context).data
        output.set_value(depth_to_organized_cloud(depth, self._info))


class LinkLabelImage(LeafSystem):
    """Drake's label_image -> the same image with the background (Drake's reserved labels)
    set to 0, so that every pixel holds its link label (0 = background or unlabelled)."""

    def __init__(self, width: int, height: int):
        super().__init__()
        self._labels = self.DeclareAbstractInputPort(
            "raw_label_image", AbstractValue.Make(ImageLabel16I(width, height))
        )
        self.DeclareAbstractOutputPort(
            "label_image",
            lambda: AbstractValue.Make(ImageLabel16I(width, height)),
            self._calc_labels,
            prerequisites_of_calc={self._labels.ticket()},
        )

    def _calc_labels(self, context, output):
        raw = self._labels.Eval(context).data
        image = output.get_mutable_value()
        image.mutable_data[:] = np.where(raw >= FIRST_RESERVED_LABEL, 0, raw)


class DepthNoise(LeafSystem):
    """depth_image -> noisy_depth_image (ImageDepth32F, m) with the noise of
    DEPTH_NOISE[kind] (thesis Table 2.2), drawn afresh at every time, reproducibly: the
    noise at time t is seeded by (seed, t in µs)."""

    def __init__(self, width: int, height: int, kind: str, seed: int = 0):
        super().__init__()
        if kind not in DEPTH_NOISE:
            raise ValueError(f"depth noise must be one of {sorted(DEPTH_NOISE)}, not {kind!r}")
        self._kind, self._seed = kind, seed
        self._depth = self.DeclareAbstractInputPort(
            "depth_image", AbstractValue.Make(ImageDepth32F(width, height))
        )
        self.DeclareAbstractOutputPort(
            "noisy_depth_image",
            lambda: AbstractValue.Make(ImageDepth32F(width, height)),
            self._calc_noisy,
            prerequisites_of_calc={self._depth.ticket(), self.time_ticket()},
        )

    def _calc_noisy(self, context, output):
        rng = np.random.default_rng([self._seed, round(context.get_time() * 1e6)])
        depth = self._depth.Eval(context).data
        output.get_mutable_value().mutable_data[:] = noisy_depth(depth, self._kind, rng)
