"""The messages of structdyn's MCAP logs: Protobuf Foxglove schemas (schema names
`foxglove.*`) and JSON with a JSON schema (NaN written as null, which Foxglove's reader
needs). Times are simulation time, ns.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence

import numpy as np
from foxglove_schemas_protobuf.CameraCalibration_pb2 import CameraCalibration
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.PackedElementField_pb2 import PackedElementField
from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage
from pydrake.math import RigidTransform
from pydrake.systems.sensors import CameraInfo

JOINT_STATE_SCHEMA = {
    "title": "structdyn.JointState",
    "type": "object",
    "properties": {
        "name": {"type": "array", "items": {"type": "string"}},
        "position": {
            "type": "array",
            "items": {"type": ["number", "null"]},
            "description": "rad or m",
        },
        "velocity": {
            "type": "array",
            "items": {"type": ["number", "null"]},
            "description": "rad/s or m/s",
        },
    },
    "required": ["name", "position", "velocity"],
}


POINT_STRIDE = 16  # bytes: x, y, z float32, label uint16, 2 bytes padding


def _timestamp(message, t_ns: int) -> None:
    message.timestamp.seconds, message.timestamp.nanos = divmod(int(t_ns), 1_000_000_000)


def encode_frame_transforms(
    frames: Sequence[tuple[str, RigidTransform]], t_ns: int, parent: str = "world"
) -> bytes:
    """`foxglove.FrameTransforms`: parent -> each (child frame id, X_parent_child)."""
    message = FrameTransforms()
    for child, X in frames:
        transform: FrameTransform = message.transforms.add()
        _timestamp(transform, t_ns)
        transform.parent_frame_id, transform.child_frame_id = parent, child
        p = X.translation()
        transform.translation.x, transform.translation.y, transform.translation.z = p
        q = X.rotation().ToQuaternion()
        r = transform.rotation
        r.w, r.x, r.y, r.z = q.w(), q.x(), q.y(), q.z()
    return message.SerializeToString()


IMAGE_ENCODINGS = {"rgb8": (np.uint8, 3), "32FC1": (np.float32, 1), "16UC1": (np.uint16, 1)}


def encode_raw_image(pixels: np.ndarray, encoding: str, frame_id: str, t_ns: int) -> bytes:
    """`foxglove.RawImage` of an (H, W) or (H, W, C) array in `encoding` (see
    IMAGE_ENCODINGS); an RGBA array is written as rgb8."""
    dtype, channels = IMAGE_ENCODINGS[encoding]
    pixels = np.asarray(pixels)
    if pixels.ndim == 3 and pixels.shape[2] > channels:
        pixels = pixels[..., :channels]
    pixels = np.ascontiguousarray(pixels.reshape(pixels.shape[0], pixels.shape[1], channels))
    message = RawImage(frame_id=frame_id, encoding=encoding)
    _timestamp(message, t_ns)
    message.height, message.width = pixels.shape[:2]
    message.step = message.width * channels * np.dtype(dtype).itemsize
    message.data = pixels.astype(dtype, copy=False).tobytes()  # int16 labels: same bits
    return message.SerializeToString()


def encode_camera_calibration(info: CameraInfo, frame_id: str, t_ns: int) -> bytes:
    """`foxglove.CameraCalibration` (pinhole, no distortion) in ROS's pixel convention."""
    fx, fy = info.focal_x(), info.focal_y()
    cx, cy = info.center_x() - 0.5, info.center_y() - 0.5
    message = CameraCalibration(frame_id=frame_id, distortion_model="plumb_bob")
    _timestamp(message, t_ns)
    message.width, message.height = info.width(), info.height()
    message.D.extend([0.0] * 5)
    message.K.extend([fx, 0, cx, 0, fy, cy, 0, 0, 1])
    message.R.extend([1, 0, 0, 0, 1, 0, 0, 0, 1])
    message.P.extend([fx, 0, cx, 0, 0, fy, cy, 0, 0, 0, 1, 0])
    return message.SerializeToString()


def encode_point_cloud(cloud: np.ndarray, labels: np.ndarray, frame_id: str, t_ns: int) -> bytes:
    """`foxglove.PointCloud` of an organized (3, H, W) cloud and its (H, W) labels: every
    pixel in row-major order (invalid points are 0, 0, 0), POINT_STRIDE bytes each."""
    _, height, width = cloud.shape
    packed = np.zeros((height * width, POINT_STRIDE // 4), np.float32)
    packed[:, :3] = cloud.reshape(3, -1).T
    label_bytes = packed.view(np.uint16)  # (N, 8): column 6 is byte offset 12
    label_bytes[:, 6] = np.asarray(labels, np.int32).reshape(-1).astype(np.uint16)
    message = PointCloud(frame_id=frame_id, point_stride=POINT_STRIDE)
    _timestamp(message, t_ns)
    message.pose.orientation.w = 1.0
    for name, offset, kind in [
        ("x", 0, PackedElementField.FLOAT32),
        ("y", 4, PackedElementField.FLOAT32),
        ("z", 8, PackedElementField.FLOAT32),
        ("label", 12, PackedElementField.UINT16),
    ]:
        message.fields.add(name=name, offset=offset, type=kind)
    message.data = packed.tobytes()
    return message.SerializeToString()


def _finite_or_null(value):
    """`value` with every non-finite float (NaN, ±inf) replaced by None, recursively."""
    if isinstance(value, float | np.floating):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite_or_null(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite_or_null(v) for v in value]
    if isinstance(value, np.ndarray):
        return _finite_or_null(value.tolist())
    return value


def json_message(value) -> bytes:
    """A JSON message's bytes: floats written exactly (shortest repr), NaN and infinities as
    null, which strict JSON readers (Foxglove's among them) accept where they refuse NaN."""
    return json.dumps(_finite_or_null(value), allow_nan=False).encode()


def encode_joint_state(names: Sequence[str], position, velocity) -> bytes:
    """JSON {name, position, velocity}; floats are written exactly (shortest repr)."""
    return json_message(
        {
            "name": list(names),
            "position": [float(x) for x in position],
            "velocity": [float(x) for x in velocity],
        }
    )


NUMBERS = {"type": "array", "items": {"type": ["number", "null"]}}
"""The JSON schema of a list of numbers (null where a value is not finite)."""


NAMES = {"type": "array", "items": {"type": "string"}}


def json_schema(title: str, properties: dict) -> dict:
    """The JSON schema of an object with these properties (each a JSON schema)."""
    return {"title": title, "type": "object", "properties": properties}
