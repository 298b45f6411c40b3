"""MCAP logs of diagram signals, readable by our reader and by Foxglove / Lichtblick.

Messages are Protobuf Foxglove schemas (schema names `foxglove.*`) or JSON with a JSON
schema; chunks are zstd-compressed. A file is written as `NAME.mcap.partial` and renamed
to `NAME.mcap` when closed; an exception, SIGTERM or normal interpreter exit still closes
it, and a file cut short (SIGKILL, power loss) is repaired by `scripts/mcap_recover.py`,
losing at most the chunk that was being written.

Standard topics written by `add_mcap_logger` (times are simulation time, ns):

  /tf                      foxglove.FrameTransforms  world -> "model/body" and "<camera>"
  /<camera>/color          foxglove.RawImage         rgb8
  /<camera>/depth          foxglove.RawImage         32FC1, metres (inf = no return)
  /<camera>/label          foxglove.RawImage         16UC1, link labels (0 = background)
  /<camera>/camera_info    foxglove.CameraCalibration  ROS pixel convention (see below)
  /<camera>/points         foxglove.PointCloud       float32 x, y, z + uint16 label, all
                                                     H*W pixels row-major, camera frame
  /<robot>/joint_states    JSON {name, position, velocity}  rad, rad/s (measured)
  /<robot>/joint_commands  JSON {name, position, velocity}  the driver's targets

`camera_info` follows ROS, where integer pixel coordinates are pixel centres, so its
cx, cy are Drake's minus 0.5 (Drake puts pixel centres at +0.5).
"""

from __future__ import annotations

import atexit
import dataclasses as dc
import json
import math
import os
import signal
import subprocess
import threading
import weakref
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from foxglove_schemas_protobuf.CameraCalibration_pb2 import CameraCalibration
from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.PackedElementField_pb2 import PackedElementField
from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage
from mcap.writer import CompressionType, Writer
from mcap_protobuf.schema import build_file_descriptor_set
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import (
    Diagram,
    DiagramBuilder,
    LeafSystem,
    OutputPort,
    PortDataType,
)
from pydrake.systems.sensors import CameraInfo

import diagrams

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


class LoggingError(ValueError):
    """A logger that cannot be set up; raised before any simulation starts."""


# --------------------------------------------------------------------------- the file


class McapFile:
    """An MCAP file being written: `<path>.partial` until `close()` renames it to `<path>`.

    `flush()` finishes the current chunk and hands it to the OS, so that a killed process
    loses at most what came after the last flush (or the last full chunk)."""

    def __init__(self, path: str | Path, chunk_size: int = 1 << 20, compression: str = "zstd"):
        self.path = Path(path)
        if self.path.suffix != ".mcap":
            raise LoggingError(f"an MCAP log path must end in .mcap, not {str(self.path)!r}")
        self.partial_path = self.path.with_name(self.path.name + ".partial")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._stream = open(self.partial_path, "wb")  # noqa: SIM115 (closed in close())
        except OSError as error:
            raise LoggingError(f"cannot write the log {str(self.path)!r}: {error}") from error
        compressions = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4}
        if compression not in compressions:
            raise LoggingError(f"compression must be zstd or lz4, not {compression!r}")
        self._writer = Writer(
            self._stream, chunk_size=chunk_size, compression=compressions[compression]
        )
        self._writer.start(profile="", library=f"structdyn {diagrams.__version__}")
        self._schemas: dict[str, int] = {}
        self._topics: dict[str, int] = {}
        self._lock = threading.Lock()
        self.closed = False
        _OPEN_FILES.add(self)
        _install_exit_handlers()

    @property
    def topics(self) -> list[str]:
        return list(self._topics)

    def protobuf_channel(self, topic: str, message_class) -> int:
        """Registers `topic` carrying `message_class` (its full name is the schema name)."""
        name = message_class.DESCRIPTOR.full_name
        if name not in self._schemas:
            descriptor = build_file_descriptor_set(message_class).SerializeToString()
            self._schemas[name] = self._writer.register_schema(name, "protobuf", descriptor)
        return self._channel(topic, self._schemas[name], "protobuf")

    def json_channel(self, topic: str, schema: dict) -> int:
        """Registers `topic` carrying JSON messages described by the JSON `schema`."""
        name = schema.get("title", topic)
        if name not in self._schemas:
            self._schemas[name] = self._writer.register_schema(
                name, "jsonschema", json.dumps(schema).encode()
            )
        return self._channel(topic, self._schemas[name], "json")

    def _channel(self, topic: str, schema_id: int, encoding: str) -> int:
        if topic in self._topics:
            raise LoggingError(f"topic {topic!r} is logged twice")
        self._topics[topic] = self._writer.register_channel(topic, encoding, schema_id)
        return self._topics[topic]

    def write(self, channel: int, log_time_ns: int, data: bytes) -> None:
        with self._lock:
            self._writer.add_message(channel, log_time_ns, data, log_time_ns)
            # The writer holds messages until a chunk is full; when it has just written
            # one, hand it to the OS at once so that it survives a SIGKILL (otherwise the
            # file buffer is empty and this costs nothing).
            self._stream.flush()

    def add_metadata(self, name: str, values: dict[str, str]) -> None:
        with self._lock:
            self._writer.add_metadata(name, {k: str(v) for k, v in values.items()})

    def flush(self) -> None:
        with self._lock:
            self._writer.flush()

    def close(self) -> Path:
        """Finishes the file (summary and footer) and renames it to its final name."""
        with self._lock:
            if self.closed:
                return self.path
            self.closed = True
            self._writer.finish()
            self._stream.close()
            os.replace(self.partial_path, self.path)
        _OPEN_FILES.discard(self)
        return self.path

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


_OPEN_FILES: weakref.WeakSet[McapFile] = weakref.WeakSet()
_HANDLERS_INSTALLED = False


def close_open_logs() -> None:
    """Closes every MCAP file still open (at exit, on SIGTERM)."""
    for log in list(_OPEN_FILES):
        log.close()


def _install_exit_handlers() -> None:
    global _HANDLERS_INSTALLED
    if _HANDLERS_INSTALLED:
        return
    _HANDLERS_INSTALLED = True
    atexit.register(close_open_logs)
    if threading.current_thread() is not threading.main_thread():
        return
    previous = signal.getsignal(signal.SIGTERM)

    def on_sigterm(signum, frame):
        close_open_logs()
        if callable(previous):
            previous(signum, frame)
        raise SystemExit(128 + signum)

    signal.signal(signal.SIGTERM, on_sigterm)


# --------------------------------------------------------------------------- encoders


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
IMAGE_TOPICS = [  # (topic suffix, station port suffix, encoding)
    ("color", "rgb_image", "rgb8"),
    ("depth", "depth_image", "32FC1"),
    ("label", "label_image", "16UC1"),
]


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


# --------------------------------------------------------------------------- the system


@dc.dataclass
class Stream:
    """One logged topic: the output ports it reads, how to encode their values at a time
    (ns) into message bytes, its channel (a Protobuf class or a JSON schema dict), and its
    period (s)."""

    topic: str
    sources: list[OutputPort]
    encode: Callable[[list, int], bytes]
    channel: object
    period: float


NUMBERS = {"type": "array", "items": {"type": ["number", "null"]}}
"""The JSON schema of a list of numbers (null where a value is not finite)."""
NAMES = {"type": "array", "items": {"type": "string"}}


def json_schema(title: str, properties: dict) -> dict:
    """The JSON schema of an object with these properties (each a JSON schema)."""
    return {"title": title, "type": "object", "properties": properties}


def json_stream(
    topic: str, source: OutputPort, title: str, encode, period: float, properties: dict
) -> Stream:
    """A Stream of one output port written as JSON: encode(value) -> a JSON-able object
    whose fields `properties` describes (JSON schemas by name)."""
    return Stream(
        topic,
        [source],
        lambda values, t_ns: json_message(encode(values[0])),
        json_schema(title, properties),
        period,
    )


class McapLogger(LeafSystem):
    """Writes its streams into an McapFile at their periods (periodic publish events), and
    flushes the file every `flush_period` seconds of simulation time. Messages are stamped
    with the simulation time plus `time_offset` (s, 0 by default), which a runner that
    restarts the clock for each run sets so that the log's times keep increasing.

    One input port per source, named `<topic>` (or `<topic>[k]` for multi-source streams).
    """

    def __init__(self, log: McapFile, streams: list[Stream], flush_period: float = 1.0):
        super().__init__()
        self._log = log
        self._flush_period = flush_period
        self._last_flush = 0.0
        self.time_offset = 0.0
        self.set_name("mcap_logger")
        self.streams = streams
        self._ports: list[list] = []
        self._channels: list[int] = []
        for stream in streams:
            if stream.period <= 0:
                raise LoggingError(f"topic {stream.topic!r}: period must be positive")
            if isinstance(stream.channel, dict):
                self._channels.append(log.json_channel(stream.topic, stream.channel))
            else:
                self._channels.append(log.protobuf_channel(stream.topic, stream.channel))
            ports = []
            for k, source in enumerate(stream.sources):
                name = stream.topic if len(stream.sources) == 1 else f"{stream.topic}[{k}]"
                if source.get_data_type() == PortDataType.kVectorValued:
                    ports.append(self.DeclareVectorInputPort(name, source.size()))
                else:
                    ports.append(self.DeclareAbstractInputPort(name, source.Allocate()))
            self._ports.append(ports)
        for period in sorted({s.period for s in streams}):
            indices = [i for i, s in enumerate(streams) if s.period == period]
            self.DeclarePeriodicPublishEvent(
                period, 0.0, lambda context, indices=indices: self._publish(context, indices)
            )

    @property
    def log(self) -> McapFile:
        return self._log

    def _publish(self, context, indices: list[int]):
        t = context.get_time() + self.time_offset
        t_ns = round(t * 1e9)
        for i in indices:
            values = [port.Eval(context) for port in self._ports[i]]
            self._log.write(self._channels[i], t_ns, self.streams[i].encode(values, t_ns))
        if t - self._last_flush >= self._flush_period:
            self._log.flush()
            self._last_flush = t

    def record_diagram(self, diagram: Diagram) -> None:
        """Stores the built diagram's Graphviz text in the file's metadata."""
        self._log.add_metadata("diagram", {"graphviz": diagram.GetGraphvizString(max_depth=2)})


def body_frames(plant: MultibodyPlant) -> list[tuple[int, str]]:
    """(body index, frame id 'model/body') of every body but the world."""
    frames = []
    for i in range(1, plant.num_bodies()):
        body = plant.get_body(BodyIndex(i))
        frames.append((i, f"{plant.GetModelInstanceName(body.model_instance())}/{body.name()}"))
    return frames


def station_streams(
    station: Diagram,
    scenario,
    image_period: float = 1 / 30,
    state_period: float = 1 / 30,
    cameras: Sequence[str] | None = None,
    point_clouds: bool = False,
) -> list[Stream]:
    """The standard streams of a station (see the module docstring)."""
    plant = station.GetSubsystemByName("plant")
    robot = station.robot_name
    joints = list(scenario.driver.joints)
    names = list(scenario.cameras) if cameras is None else list(cameras)
    unknown = [c for c in names if c not in scenario.cameras]
    if unknown:
        raise LoggingError(f"cameras {unknown} are not in scenario {scenario.name!r}")
    frames = body_frames(plant)
    m = len(joints)
    port = station.GetOutputPort

    def tf(values, t_ns):
        poses, *camera_poses = values
        listed = [(frame, poses[i]) for i, frame in frames]
        listed += list(zip(names, camera_poses, strict=True))
        return encode_frame_transforms(listed, t_ns)

    streams = [
        Stream(
            "/tf",
            [port("body_poses")] + [port(f"{c}.X_WC") for c in names],
            tf,
            FrameTransforms,
            state_period,
        ),
        Stream(
            f"/{robot}/joint_states",
            [port(f"{robot}.joint_state")],
            lambda v, t: encode_joint_state(joints, v[0][:m], v[0][m:]),
            JOINT_STATE_SCHEMA,
            state_period,
        ),
        Stream(
            f"/{robot}/joint_commands",
            [port(f"{robot}.commanded_position"), port(f"{robot}.commanded_velocity")],
            lambda v, t: encode_joint_state(joints, v[0], v[1]),
            JOINT_STATE_SCHEMA,
            state_period,
        ),
    ]
    for c in names:
        info = station.GetSubsystemByName(f"{c}.point_cloud").camera_info
        for kind, port_name, encoding in IMAGE_TOPICS:
            streams.append(
                Stream(
                    f"/{c}/{kind}",
                    [port(f"{c}.{port_name}")],
                    lambda v, t, c=c, e=encoding: encode_raw_image(v[0].data, e, c, t),
                    RawImage,
                    image_period,
                )
            )
        streams += [
            Stream(
                f"/{c}/camera_info",
                [port(f"{c}.X_WC")],
                lambda v, t, c=c, info=info: encode_camera_calibration(info, c, t),
                CameraCalibration,
                image_period,
            ),
        ]
        if point_clouds:
            streams.append(
                Stream(
                    f"/{c}/points",
                    [port(f"{c}.point_cloud"), port(f"{c}.label_image")],
                    lambda v, t, c=c: encode_point_cloud(v[0], v[1].data, c, t),
                    PointCloud,
                    image_period,
                )
            )
    return streams


def add_mcap_logger(
    builder: DiagramBuilder,
    station: Diagram,
    path: str | Path,
    scenario,
    *,
    extra_streams: Sequence[Stream] = (),
    extra_ports: dict[str, str] | None = None,
    image_period: float = 1 / 30,
    state_period: float = 1 / 30,
    cameras: Sequence[str] | None = None,
    point_clouds: bool = False,
    chunk_size: int = 1 << 20,
    flush_period: float = 1.0,
) -> McapLogger:
    """Adds an McapLogger writing `path` (a `.mcap` file) with the station's standard
    streams, `extra_streams`, and `extra_ports` ({topic: station output port name}, logged
    as JSON arrays at state_period); returns it. `point_clouds` also logs each camera's
    organized cloud on /<camera>/points (16 bytes a pixel; off by default: it repeats the
    depth image, and `LogReader.point_clouds` derives it from depth and camera_info).
    Every problem (unknown port or camera, topic clash, unwritable path) raises
    LoggingError before any simulation starts."""
    streams = station_streams(station, scenario, image_period, state_period, cameras, point_clouds)
    for topic, port_name in (extra_ports or {}).items():
        if not station.HasOutputPort(port_name):
            raise LoggingError(f"the station has no output port {port_name!r} (for {topic!r})")
        streams.append(
            Stream(
                topic,
                [station.GetOutputPort(port_name)],
                lambda v, t: json_message({"value": np.asarray(v[0], float)}),
                json_schema(f"structdyn.Vector.{port_name}", {"value": NUMBERS}),
                state_period,
            )
        )
    streams += list(extra_streams)
    topics = [s.topic for s in streams]
    clashes = sorted({t for t in topics if topics.count(t) > 1})
    if clashes:
        raise LoggingError(f"topics logged twice: {clashes}")
    log = McapFile(path, chunk_size=chunk_size)
    log.add_metadata("structdyn", {"version": diagrams.__version__, "git_commit": git_commit()})
    log.add_metadata("scenario", {"name": scenario.name, "yaml": scenario_yaml(scenario)})
    logger = builder.AddSystem(McapLogger(log, streams, flush_period))
    for stream, ports in zip(streams, logger._ports, strict=True):
        for source, port in zip(stream.sources, ports, strict=True):
            builder.Connect(source, port)
    return logger


def scenario_yaml(scenario) -> str:
    """The resolved scenario as YAML (Drake's yaml_dump_typed)."""
    from pydrake.common.yaml import yaml_dump_typed

    return yaml_dump_typed(scenario)


def git_commit() -> str:
    """The repository's HEAD commit (with '-dirty' for uncommitted changes), or 'unknown'."""
    root = Path(__file__).resolve().parent.parent
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=5
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain"], cwd=root, capture_output=True, text=True, timeout=5
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return (commit + ("-dirty" if dirty else "")) or "unknown"


# --------------------------------------------------------------------------- recovery


def recover_log(source: str | Path, target: str | Path) -> dict[str, int]:
    """Rewrites a cut-short MCAP file (no summary or footer, e.g. a `.partial` left by a
    killed process) into a valid, indexed one, keeping every record up to the first
    incomplete or corrupt one (so at most the chunk being written is lost). Returns the
    counts of recovered messages, channels and metadata records."""
    from mcap.records import Channel, Chunk, Message, Metadata, Schema
    from mcap.stream_reader import StreamReader, breakup_chunk

    source, target = Path(source), Path(target)
    if source.resolve() == target.resolve():
        raise LoggingError("recover into a new file, not over the damaged one")
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    messages: list[Message] = []
    metadata: list[Metadata] = []

    def take(record):
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, Message):
            messages.append(record)
        elif isinstance(record, Metadata):
            metadata.append(record)

    with open(source, "rb") as stream:
        reader = StreamReader(stream, emit_chunks=True)
        try:
            for record in reader.records:
                if isinstance(record, Chunk):
                    for inner in breakup_chunk(record, validate_crc=True):
                        take(inner)
                else:
                    take(record)
        except Exception:  # the cut: a truncated or corrupt record ends the readable part
            pass
    with open(target, "wb") as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD)
        writer.start(profile="", library=f"structdyn {diagrams.__version__} (recovered)")
        schema_ids = {
            i: writer.register_schema(s.name, s.encoding, s.data) for i, s in schemas.items()
        }
        channel_ids = {
            i: writer.register_channel(
                c.topic, c.message_encoding, schema_ids.get(c.schema_id, 0), c.metadata
            )
            for i, c in channels.items()
        }
        kept = 0
        for message in messages:
            if message.channel_id in channel_ids:
                writer.add_message(
                    channel_ids[message.channel_id],
                    message.log_time,
                    message.data,
                    message.publish_time,
                    message.sequence,
                )
                kept += 1
        for record in metadata:
            writer.add_metadata(record.name, record.metadata)
        writer.finish()
    return {"messages": kept, "channels": len(channel_ids), "metadata": len(metadata)}
