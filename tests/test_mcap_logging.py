"""MCAP logging: round trip, forward kinematics, crash safety and bad input."""

import copy
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem, PortDataType
from pydrake.systems.primitives import ConstantVectorSource
from pydrake.systems.sensors import CameraInfo

from diagrams.logs.encoders import NUMBERS, encode_camera_calibration, json_message
from diagrams.logs.mcap_file import LoggingError, McapFile, recover_log
from diagrams.logs.mcap_logging import add_mcap_logger, json_stream
from diagrams.logs.mcap_reader import LogReader
from diagrams.sim.motions import SinusoidalJointVelocity
from diagrams.sim.scenarios import load_scenario
from diagrams.sim.station import make_station

PERIOD = 1 / 30


class Probe(LeafSystem):
    """Keeps a copy of what the given ports produce at the logger's period."""

    def __init__(self, sources):
        super().__init__()
        self.samples = {name: [] for name in sources}
        self._ports = {}
        for name, source in sources.items():
            if source.get_data_type() == PortDataType.kVectorValued:
                self._ports[name] = self.DeclareVectorInputPort(name, source.size())
            else:
                self._ports[name] = self.DeclareAbstractInputPort(name, source.Allocate())
        self.DeclarePeriodicPublishEvent(PERIOD, 0.0, self._sample)

    def _sample(self, context):
        for name, port in self._ports.items():
            value = port.Eval(context)
            is_image = hasattr(value, "data") and not isinstance(value, np.ndarray)
            self.samples[name].append(np.array(value.data) if is_image else copy.deepcopy(value))


def build_logged_run(path, scenario, **logger_options):
    builder = DiagramBuilder()
    station = builder.AddSystem(make_station(scenario))
    motion = builder.AddSystem(SinusoidalJointVelocity(np.full(7, 0.4), frequency=1.0))
    builder.Connect(motion.get_output_port(), station.GetInputPort("baxter.velocity_command"))
    logger = add_mcap_logger(builder, station, path, scenario, **logger_options)
    names = [
        "baxter.joint_state",
        "baxter.commanded_position",
        "camera0.rgb_image",
        "camera0.depth_image",
        "camera0.label_image",
        "camera0.point_cloud",
        "body_poses",
    ]
    probe = builder.AddSystem(Probe({n: station.GetOutputPort(n) for n in names}))
    for name in names:
        builder.Connect(station.GetOutputPort(name), probe.GetInputPort(name))
    diagram = builder.Build()
    logger.record_diagram(diagram)
    return diagram, station, logger, probe


@pytest.fixture(scope="module")
def logged_run(tmp_path_factory):
    path = tmp_path_factory.mktemp("log") / "run.mcap"
    scenario = load_scenario("baxter")
    diagram, station, logger, probe = build_logged_run(
        path, scenario, point_clouds=True, color=True
    )
    Simulator(diagram).AdvanceTo(0.3)
    assert logger.log.partial_path.exists() and not path.exists()
    logger.log.close()
    assert path.exists() and not logger.log.partial_path.exists()
    return LogReader(path), station, probe


def test_topics_schemas_and_metadata(logged_run):
    reader, _, _ = logged_run
    topics = reader.topics()
    expected = {
        "/tf": "foxglove.FrameTransforms",
        "/camera0/color": "foxglove.RawImage",
        "/camera0/depth": "foxglove.RawImage",
        "/camera0/label": "foxglove.RawImage",
        "/camera0/camera_info": "foxglove.CameraCalibration",
        "/camera0/points": "foxglove.PointCloud",
        "/baxter/joint_states": "structdyn.JointState",
        "/baxter/joint_commands": "structdyn.JointState",
    }
    assert {t: s for t, (s, _) in topics.items()} == expected
    assert all(count == 10 for _, count in topics.values())  # t = 0, 1/30, ..., 0.3
    metadata = reader.metadata()
    assert metadata["scenario"]["name"] == "baxter"
    assert "camera0" in metadata["scenario"]["yaml"]
    assert metadata["structdyn"]["version"] == "0.1.0" and metadata["structdyn"]["git_commit"]
    assert "digraph" in metadata["diagram"]["graphviz"]


def test_log_times_are_simulation_time_in_ns(logged_run):
    reader, _, _ = logged_run
    times, _ = reader.images("/camera0/depth")
    np.testing.assert_array_equal(times, np.round(np.arange(10) * PERIOD * 1e9).astype(np.int64))


def test_images_and_clouds_round_trip_bit_exactly(logged_run):
    reader, _, probe = logged_run
    _, color = reader.images("/camera0/color")
    _, depth = reader.images("/camera0/depth")
    _, label = reader.images("/camera0/label")
    _, points, point_labels = reader.point_clouds("/camera0/points")
    s = probe.samples
    np.testing.assert_array_equal(color, [im[..., :3] for im in s["camera0.rgb_image"]])
    np.testing.assert_array_equal(depth, [im[..., 0] for im in s["camera0.depth_image"]])
    np.testing.assert_array_equal(label, [im[..., 0] for im in s["camera0.label_image"]])
    np.testing.assert_array_equal(points, s["camera0.point_cloud"])
    np.testing.assert_array_equal(point_labels, label)
    assert label.dtype == np.uint16 and label.max() == 7


def test_the_default_log_leaves_the_cloud_out_and_the_reader_derives_it(tmp_path):
    """Colour is logged on request only. /camera0/points repeats the depth image: by
    default it is not logged, and
    LogReader.point_clouds derives the same points, bit for bit, from depth and
    camera_info."""
    path = tmp_path / "default.mcap"
    diagram, _, logger, probe = build_logged_run(path, load_scenario("baxter"))
    Simulator(diagram).AdvanceTo(0.1)
    logger.log.close()
    reader = LogReader(path)
    assert "/camera0/points" not in reader.topics() and "/camera0/color" not in reader.topics()
    _, points, labels = reader.point_clouds("/camera0/points")
    np.testing.assert_array_equal(points, probe.samples["camera0.point_cloud"])
    _, label = reader.images("/camera0/label")
    np.testing.assert_array_equal(labels, label)


def test_joint_states_and_commands_round_trip(logged_run):
    reader, _, probe = logged_run
    names, _, q, v = reader.joint_states("/baxter/joint_states")
    assert names == [f"right_{j}" for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")]
    state = np.array(probe.samples["baxter.joint_state"])
    np.testing.assert_allclose(q, state[:, :7], rtol=0, atol=1e-9)
    np.testing.assert_allclose(v, state[:, 7:], rtol=0, atol=1e-9)
    _, _, q_cmd, _ = reader.joint_states("/baxter/joint_commands")
    np.testing.assert_allclose(q_cmd, probe.samples["baxter.commanded_position"], atol=1e-9)
    assert np.ptp(q[:, 0]) > 0.05  # the arm moved


def test_tf_agrees_with_forward_kinematics_at_the_logged_joint_states(logged_run):
    reader, station, probe = logged_run
    plant = station.GetSubsystemByName("plant")
    context = plant.CreateDefaultContext()
    _, _, q, _ = reader.joint_states("/baxter/joint_states")
    _, frames = reader.transforms("/tf")
    arm = [plant.GetJointByName(n) for n in reader.joint_states("/baxter/joint_states")[0]]
    links = ["right_upper_shoulder", "right_lower_elbow", "right_wrist", "right_hand"]
    for k in range(len(q)):
        for joint, qk in zip(arm, q[k], strict=True):
            joint.set_angle(context, qk)
        for link in links:
            X = plant.EvalBodyPoseInWorld(context, plant.GetBodyByName(link)).GetAsMatrix4()
            np.testing.assert_allclose(frames[f"baxter/{link}"][k], X, atol=1e-9)
    # and the logged camera frame is the camera's pose
    X_WC = station.GetOutputPort("camera0.X_WC").Eval(station.CreateDefaultContext())
    np.testing.assert_allclose(frames["camera0"][0], X_WC.GetAsMatrix4(), atol=1e-9)


def test_camera_calibration_uses_the_ros_pixel_convention():
    from foxglove_schemas_protobuf.CameraCalibration_pb2 import CameraCalibration

    info = CameraInfo(320, 240, 294.68, 294.68, 160.25, 120.25)
    message = CameraCalibration.FromString(encode_camera_calibration(info, "camera0", 0))
    np.testing.assert_allclose(message.K, [294.68, 0, 159.75, 0, 294.68, 119.75, 0, 0, 1])
    assert (message.width, message.height) == (320, 240)


def test_unknown_port_clash_and_unwritable_path_fail_before_simulating(tmp_path):
    scenario = load_scenario("baxter")
    builder = DiagramBuilder()
    station = builder.AddSystem(make_station(scenario))
    with pytest.raises(LoggingError, match="no output port 'baxter.torques'"):
        add_mcap_logger(
            builder, station, tmp_path / "a.mcap", scenario, extra_ports={"/x": "baxter.torques"}
        )
    with pytest.raises(LoggingError, match=r"logged twice: \['/tf'\]"):
        add_mcap_logger(
            builder, station, tmp_path / "b.mcap", scenario, extra_ports={"/tf": "body_poses"}
        )
    with pytest.raises(LoggingError, match="camera9"):
        add_mcap_logger(builder, station, tmp_path / "c.mcap", scenario, cameras=["camera9"])
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(LoggingError, match="cannot write the log"):
        add_mcap_logger(builder, station, blocker / "d.mcap", scenario)
    with pytest.raises(LoggingError, match="end in .mcap"):
        McapFile(tmp_path / "e.log")
    assert not list(tmp_path.glob("*.mcap*"))


CHILD = r"""
import sys, numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from diagrams.logs.mcap_logging import add_mcap_logger
from diagrams.sim.scenarios import load_scenario
from diagrams.sim.station import make_station
scenario = load_scenario("baxter")
builder = DiagramBuilder()
station = builder.AddSystem(make_station(scenario))
logger = add_mcap_logger(builder, station, sys.argv[1], scenario, cameras=[],
                         state_period=0.01, chunk_size=4096, flush_period=1e9)
simulator = Simulator(builder.Build())
for k in range(1, 100000):
    simulator.AdvanceTo(k * 0.01)
    print(3 * (k + 1), flush=True)  # messages handed to the writer so far
    if k == 50 and sys.argv[2] == "raise":
        raise RuntimeError("a crash in the middle of a run")
"""


def start_child(tmp_path, mode):
    script = tmp_path / "child.py"
    script.write_text(CHILD)
    path = tmp_path / "run.mcap"
    child = subprocess.Popen(
        [sys.executable, str(script), str(path), mode],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    return child, path


def wait_for_messages(child, count):
    written = 0
    while written < count:
        line = child.stdout.readline()
        assert line, child.stderr.read()
        written = int(line)
    return written


def test_sigkill_leaves_a_partial_file_that_recovers(tmp_path):
    child, path = start_child(tmp_path, "run")
    written = wait_for_messages(child, 600)
    child.send_signal(signal.SIGKILL)
    child.wait()
    partial = path.with_name("run.mcap.partial")
    assert partial.exists() and not path.exists()
    with pytest.raises(ValueError, match="mcap_recover"):
        LogReader(partial)
    counts = recover_log(partial, tmp_path / "recovered.mcap")
    reader = LogReader(tmp_path / "recovered.mcap")
    _, times, q, _ = reader.joint_states("/baxter/joint_states")
    message_size = min(len(m.data) for m in _raw_messages(tmp_path / "recovered.mcap"))
    per_chunk = 4096 // message_size + 1
    assert counts["messages"] >= written - per_chunk
    assert counts["channels"] == 3 and counts["metadata"] == 2
    assert np.all(np.diff(times) > 0) and q.shape[1] == 7


def _raw_messages(path):
    from mcap.reader import make_reader

    with open(path, "rb") as stream:
        return [m for _, _, m in make_reader(stream).iter_messages()]


@pytest.mark.parametrize("mode", ["sigterm", "raise"])
def test_sigterm_or_an_exception_still_finishes_the_file(tmp_path, mode):
    child, path = start_child(tmp_path, "raise" if mode == "raise" else "run")
    if mode == "sigterm":
        wait_for_messages(child, 150)
        child.send_signal(signal.SIGTERM)
    child.wait(timeout=60)
    assert child.returncode != 0
    deadline = time.time() + 5
    while not path.exists() and time.time() < deadline:
        time.sleep(0.05)
    assert path.exists() and not path.with_name("run.mcap.partial").exists()
    _, times, _, _ = LogReader(path).joint_states("/baxter/joint_states")
    assert len(times) >= 50
    assert os.path.getsize(path) > 1000


def test_json_messages_write_non_finite_numbers_as_null():
    """Strict JSON readers (Foxglove's) refuse NaN: it is written null, at any depth."""
    message = json_message(
        {"residual_norm": float("nan"), "v": np.array([1.5, np.inf]), "n": [np.float32(-np.inf)]}
    )
    assert json.loads(message) == {"residual_norm": None, "v": [1.5, None], "n": [None]}
    assert b"NaN" not in message and b"Infinity" not in message
    assert json.loads(json_message({"q": [0.1, 1e-300]})) == {"q": [0.1, 1e-300]}  # exact


def test_a_json_stream_schema_lists_its_properties():
    source = ConstantVectorSource([1.0]).get_output_port()
    stream = json_stream(
        "/x", source, "structdyn.X", lambda v: {"value": v}, 0.1, {"value": NUMBERS}
    )
    assert stream.channel == {
        "title": "structdyn.X",
        "type": "object",
        "properties": {"value": NUMBERS},
    }
