"""MCAP logs of diagram signals, readable by our reader and by Foxglove / Lichtblick.

The logger system and the station's standard streams; the file itself is
`diagrams.logs.mcap_file`'s, the messages `diagrams.logs.encoders`'.

Standard topics written by `add_mcap_logger` (times are simulation time, ns):

  /tf                      foxglove.FrameTransforms  world -> "model/body" and "<camera>"
  /<camera>/color          foxglove.RawImage         rgb8 (on request: rendering colour
                                                     costs as much as depth and labels)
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

import dataclasses as dc
import subprocess
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from foxglove_schemas_protobuf.CameraCalibration_pb2 import CameraCalibration
from foxglove_schemas_protobuf.FrameTransforms_pb2 import FrameTransforms
from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import (
    Diagram,
    DiagramBuilder,
    LeafSystem,
    OutputPort,
    PortDataType,
)

import diagrams
from diagrams.logs.encoders import (
    JOINT_STATE_SCHEMA,
    NUMBERS,
    encode_camera_calibration,
    encode_frame_transforms,
    encode_joint_state,
    encode_point_cloud,
    encode_raw_image,
    json_message,
    json_schema,
)
from diagrams.logs.mcap_file import LoggingError, McapFile

# --------------------------------------------------------------------------- the file


# --------------------------------------------------------------------------- encoders


IMAGE_TOPICS = [  # (topic suffix, station port suffix, encoding)
    ("color", "rgb_image", "rgb8"),
    ("depth", "depth_image", "32FC1"),
    ("label", "label_image", "16UC1"),
]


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
    color: bool = False,
) -> list[Stream]:
    """The standard streams of a station (see the module docstring), colour and the
    organized clouds only if asked for."""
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
            if kind == "color" and not color:
                continue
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
    color: bool = False,
    chunk_size: int = 1 << 20,
    flush_period: float = 1.0,
) -> McapLogger:
    """Adds an McapLogger writing `path` (a `.mcap` file) with the station's standard
    streams, `extra_streams`, and `extra_ports` ({topic: station output port name}, logged
    as JSON arrays at state_period); returns it. `point_clouds` also logs each camera's
    organized cloud on /<camera>/points (16 bytes a pixel; off by default: it repeats the
    depth image, and `LogReader.point_clouds` derives it from depth and camera_info);
    `color` logs each camera's colour image on /<camera>/color (off by default: the
    networks read depth, and rendering colour halves the station's real-time rate).
    Every problem (unknown port or camera, topic clash, unwritable path) raises
    LoggingError before any simulation starts."""
    streams = station_streams(
        station, scenario, image_period, state_period, cameras, point_clouds, color
    )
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
    root = Path(__file__).resolve().parents[2]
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
