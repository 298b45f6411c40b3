"""Timings of the Baxter station: renders per variant and the real-time factor with a
camera and with MCAP logging (`scripts/bench.py`'s render and rtf sections)."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.sensors import ImageDepth32F, ImageLabel16I

from diagrams.logs.mcap_logging import add_mcap_logger
from diagrams.sim.motions import SinusoidalJointVelocity
from diagrams.sim.scenarios import load_scenario
from diagrams.sim.station import make_station

MODES = {
    "plain": "no camera, no logging",
    "camera": "camera depth+label at 30 Hz",
    "log": "MCAP logging, the default topics, 30 Hz",
    "log_color": "MCAP logging with /camera0/color too",
    "log_clouds": "MCAP logging with /camera0/points too",
}

VARIANTS = [("primitive", 0.9), ("realistic", 0.9), ("realistic", 0.97), ("realistic", 0.0)]


def render_times(variant: str, decimation: float, frames: int) -> tuple[float, np.ndarray]:
    """Median seconds per depth+label render over `frames` arm poses, and the last mask."""
    scenario = load_scenario("baxter")
    scenario.visual_variant, scenario.mesh_decimation = variant, decimation
    station = make_station(scenario)
    context = station.CreateDefaultContext()
    plant = station.GetSubsystemByName("plant")
    plant_context = plant.GetMyMutableContextFromRoot(context)
    depth = station.GetOutputPort("camera0.depth_image")
    label = station.GetOutputPort("camera0.label_image")
    depth.Eval(context)  # the first render sets up the renderer
    rng = np.random.default_rng(0)
    arm = [plant.GetJointByName(f"right_{j}") for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")]
    times = []
    for _ in range(frames):
        for joint in arm:
            joint.set_angle(plant_context, joint.get_angle(plant_context) + rng.normal(0, 0.02))
        start = time.perf_counter()
        depth.Eval(context)
        mask = label.Eval(context).data.squeeze() > 0
        times.append(time.perf_counter() - start)
    # the last pose is the same for every variant (same seed), so masks compare
    return float(np.median(times)), mask


class CameraSampler(LeafSystem):
    """Pulls depth and label images at `rate` Hz, as a data recorder would."""

    def __init__(self, width: int, height: int, rate: float):
        super().__init__()
        self._depth = self.DeclareAbstractInputPort(
            "depth", AbstractValue.Make(ImageDepth32F(width, height))
        )
        self._label = self.DeclareAbstractInputPort(
            "label", AbstractValue.Make(ImageLabel16I(width, height))
        )
        self.DeclarePeriodicPublishEvent(1.0 / rate, 0.0, self._sample)

    def _sample(self, context):
        self._depth.Eval(context)
        self._label.Eval(context)


def real_time_factor(mode: str, duration: float, log_dir: Path) -> tuple[float, float]:
    """Real-time factor of the Baxter station with `mode` 'plain', 'camera' (depth and
    label at 30 Hz), 'log' (the default MCAP topics at 30 Hz), 'log_color' (those and
    the colour image) or 'log_clouds' (those and the organized cloud), and MB written
    per simulated second."""
    builder = DiagramBuilder()
    scenario = load_scenario("baxter")
    station = builder.AddSystem(make_station(scenario))
    motion = builder.AddSystem(SinusoidalJointVelocity(np.full(7, 0.3)))
    builder.Connect(motion.get_output_port(), station.GetInputPort("baxter.velocity_command"))
    logger = None
    if mode == "camera":
        sampler = builder.AddSystem(CameraSampler(320, 240, 30.0))
        builder.Connect(station.GetOutputPort("camera0.depth_image"), sampler.get_input_port(0))
        builder.Connect(station.GetOutputPort("camera0.label_image"), sampler.get_input_port(1))
    elif mode.startswith("log"):
        logger = add_mcap_logger(
            builder,
            station,
            log_dir / f"{mode}.mcap",
            scenario,
            point_clouds=mode == "log_clouds",
            color=mode == "log_color",
        )
    simulator = Simulator(builder.Build())
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(duration)
    size = logger.log.close().stat().st_size / 1e6 if logger else 0.0
    return duration / (time.perf_counter() - start), size / duration
