"""Reading structdyn's MCAP logs back as numpy arrays (see `diagrams.logs.mcap_logging`)."""

from __future__ import annotations

import json
from collections import defaultdict
from collections.abc import Iterator
from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory
from pydrake.systems.sensors import CameraInfo

from diagrams.logs.encoders import IMAGE_ENCODINGS, POINT_STRIDE
from diagrams.sim.sensors import depth_to_organized_cloud


class LogReader:
    """A finished (indexed) MCAP log. Times are simulation times in nanoseconds."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        if not self.path.exists():
            raise FileNotFoundError(f"no log at {str(self.path)!r}")
        self._decoders = DecoderFactory()
        try:
            with open(self.path, "rb") as stream:
                summary = make_reader(stream).get_summary()
        except Exception:  # a file cut short fails in many ways inside mcap's reader
            summary = None
        if summary is None:
            raise ValueError(
                f"{str(self.path)!r} has no summary (a cut-short file?): "
                "repair it with scripts/mcap_recover.py"
            )
        self._summary = summary

    def topics(self) -> dict[str, tuple[str, int]]:
        """Topic -> (schema name, message count)."""
        counts = self._summary.statistics.channel_message_counts if self._summary.statistics else {}
        result = {}
        for channel_id, channel in self._summary.channels.items():
            schema = self._summary.schemas.get(channel.schema_id)
            result[channel.topic] = (schema.name if schema else "", counts.get(channel_id, 0))
        return result

    def metadata(self) -> dict[str, dict[str, str]]:
        with open(self.path, "rb") as stream:
            return {m.name: dict(m.metadata) for m in make_reader(stream).iter_metadata()}

    def messages(self, topic: str) -> Iterator[tuple[int, object]]:
        """(log time, decoded message) in log-time order: Protobuf objects or JSON dicts."""
        if topic not in self.topics():
            raise KeyError(
                f"no topic {topic!r} in {str(self.path)!r}; topics: {sorted(self.topics())}"
            )
        with open(self.path, "rb") as stream:
            reader = make_reader(stream)
            decoder = None
            for schema, channel, message in reader.iter_messages(
                topics=[topic], log_time_order=True
            ):
                if channel.message_encoding == "json":
                    yield message.log_time, json.loads(message.data)
                    continue
                if decoder is None:
                    decoder = self._decoders.decoder_for(channel.message_encoding, schema)
                yield message.log_time, decoder(message.data)

    def images(self, topic: str) -> tuple[np.ndarray, np.ndarray]:
        """Times (N,) and pixels (N, H, W) or (N, H, W, 3) of a foxglove.RawImage topic."""
        times, frames = [], []
        for t, image in self.messages(topic):
            dtype, channels = IMAGE_ENCODINGS[image.encoding]
            pixels = np.frombuffer(image.data, dtype).reshape(image.height, image.width, channels)
            times.append(t)
            frames.append(pixels[..., 0] if channels == 1 else pixels)
        return np.array(times, np.int64), np.array(frames)

    def camera_info(self, camera: str) -> CameraInfo:
        """The intrinsics of /<camera>/camera_info (Drake's pixel convention)."""
        _, calibration = next(self.messages(f"/{camera.strip('/')}/camera_info"))
        fx, _, cx, _, fy, cy = calibration.K[:6]
        return CameraInfo(calibration.width, calibration.height, fx, fy, cx + 0.5, cy + 0.5)

    def point_clouds(self, topic: str, shape: tuple[int, int] | None = None):
        """Times (N,), organized points (N, 3, H, W) float32 (camera frame, m; invalid = 0)
        and labels (N, H, W) uint16 of a /<camera>/points topic; `shape` (H, W) defaults
        to the camera_info's. A log without that topic (the default) gives the same
        arrays derived from /<camera>/depth, camera_info and label."""
        camera = topic.rsplit("/", 1)[0]
        if topic not in self.topics():
            return self._derived_point_clouds(camera)
        if shape is None:
            info = self.camera_info(camera)
            shape = (info.height(), info.width())
        times, points, labels = [], [], []
        for t, cloud in self.messages(topic):
            if cloud.point_stride != POINT_STRIDE:
                raise ValueError(f"{topic}: point stride {cloud.point_stride}, not {POINT_STRIDE}")
            packed = np.frombuffer(cloud.data, np.float32).reshape(-1, POINT_STRIDE // 4)
            times.append(t)
            points.append(packed[:, :3].T.reshape(3, *shape))
            labels.append(packed.view(np.uint16)[:, 6].reshape(shape))
        return np.array(times, np.int64), np.array(points), np.array(labels)

    def _derived_point_clouds(self, camera: str):
        """`point_clouds` from a camera's depth, camera_info and label topics."""
        if f"{camera}/depth" not in self.topics():
            raise KeyError(f"the log has neither {camera}/points nor {camera}/depth")
        info = self.camera_info(camera)
        times, depth = self.images(f"{camera}/depth")
        points = np.array([depth_to_organized_cloud(d, info) for d in depth])
        labels = np.zeros(depth.shape, np.uint16)
        if f"{camera}/label" in self.topics():
            label_times, labels = self.images(f"{camera}/label")
            if not np.array_equal(label_times, times):
                raise ValueError(f"{camera}/label and {camera}/depth are not at the same times")
        return times, points, labels

    def joint_states(self, topic: str):
        """Joint names, times (N,), positions (N, n) and velocities (N, n) of a JSON
        joint_states or joint_commands topic."""
        names, times, positions, velocities = None, [], [], []
        for t, message in self.messages(topic):
            names = message["name"]
            times.append(t)
            positions.append(message["position"])
            velocities.append(message["velocity"])
        return names, np.array(times, np.int64), np.array(positions), np.array(velocities)

    def transforms(self, topic: str = "/tf") -> tuple[np.ndarray, dict[str, np.ndarray]]:
        """Times (N,) and, per child frame id, the (N, 4, 4) poses in the parent frame."""
        times, poses = [], defaultdict(list)
        for t, message in self.messages(topic):
            times.append(t)
            for transform in message.transforms:
                w, x, y, z = (
                    transform.rotation.w,
                    transform.rotation.x,
                    transform.rotation.y,
                    transform.rotation.z,
                )
                T = np.eye(4)
                T[:3, :3] = [
                    [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                    [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                    [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
                ]
                T[:3, 3] = (
                    transform.translation.x,
                    transform.translation.y,
                    transform.translation.z,
                )
                poses[transform.child_frame_id].append(T)
        return np.array(times, np.int64), {k: np.array(v) for k, v in poses.items()}
