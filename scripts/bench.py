#!/usr/bin/env python3
"""Benchmarks, measured side by side in one run (`make bench`).

Prints: depth+label render time per 320x240 frame for each visual variant (and the ratio
to the primitive one), the realistic meshes' silhouette agreement with the undecimated
meshes, and the Baxter station's real-time factor without and with the 30 Hz camera.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.sensors import ImageDepth32F, ImageLabel16I

from diagrams.motions import SinusoidalJointVelocity
from diagrams.scenarios import load_scenario
from diagrams.station import make_station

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


def real_time_factor(with_camera: bool, duration: float) -> float:
    builder = DiagramBuilder()
    station = builder.AddSystem(make_station(load_scenario("baxter")))
    motion = builder.AddSystem(SinusoidalJointVelocity(np.full(7, 0.3)))
    builder.Connect(motion.get_output_port(), station.GetInputPort("baxter.velocity_command"))
    if with_camera:
        sampler = builder.AddSystem(CameraSampler(320, 240, 30.0))
        builder.Connect(station.GetOutputPort("camera0.depth_image"), sampler.get_input_port(0))
        builder.Connect(station.GetOutputPort("camera0.label_image"), sampler.get_input_port(1))
    simulator = Simulator(builder.Build())
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(duration)
    return duration / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=30, help="renders per variant")
    parser.add_argument("--duration", type=float, default=5.0, help="simulated seconds for RTF")
    args = parser.parse_args()

    print(f"Baxter camera0, 320x240 depth+label, median of {args.frames} poses")
    results = {key: render_times(*key, args.frames) for key in VARIANTS}
    base = results[("primitive", 0.9)][0]
    full_mask = results[("realistic", 0.0)][1]
    print(f"{'variant':<28}{'ms/frame':>10}{'x primitive':>13}{'IoU vs full meshes':>20}")
    for (variant, decimation), (seconds, mask) in results.items():
        name = variant if variant == "primitive" else f"realistic, {decimation:.0%} removed"
        iou = (mask & full_mask).sum() / (mask | full_mask).sum()
        print(f"{name:<28}{1000 * seconds:>10.1f}{seconds / base:>13.2f}{iou:>20.3f}")
    without = real_time_factor(False, args.duration)
    with_camera = real_time_factor(True, args.duration)
    print(f"\nBaxter station, primitive visuals, {args.duration:.0f} s of sinusoidal motion")
    print(f"real-time factor without camera       {without:6.2f}")
    slower = without / with_camera
    print(f"real-time factor with camera at 30 Hz {with_camera:6.2f}  ({slower:.2f}x slower)")


if __name__ == "__main__":
    main()
