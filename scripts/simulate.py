#!/usr/bin/env python3
"""Build and run any station scenario with a default motion (a slow sinusoid on every
driven joint), optionally live in Meshcat and recorded to a standalone HTML file.

Example:
  python scripts/simulate.py --scenario baxter --duration 5 --meshcat --record runs/baxter.html
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from tqdm import tqdm

from diagrams.cli import nonnegative_float, output_folder, positive_float, script_parser
from diagrams.logs.mcap_file import LoggingError
from diagrams.logs.mcap_logging import add_mcap_logger
from diagrams.sim.meshcat_tools import save_recording, start_meshcat, write_run_config
from diagrams.sim.motions import SinusoidalJointVelocity
from diagrams.sim.scenarios import (
    VISUAL_VARIANTS,
    ScenarioError,
    available_scenarios,
    load_scenario,
)
from diagrams.sim.station import make_station
from learned_systems.common.run_folder import finish_run

PROGRESS_STEP = 0.1
"""Simulated seconds between progress-bar updates."""


def parse_args(argv=None) -> argparse.Namespace:
    parser = script_parser(__doc__)
    parser.add_argument(
        "--scenario",
        default="baxter",
        help=f"scenario name ({', '.join(available_scenarios())}) or a YAML path",
    )
    parser.add_argument("--duration", type=positive_float, default=5.0, help="simulated seconds")
    parser.add_argument(
        "--amplitude",
        type=nonnegative_float,
        default=0.3,
        help="sinusoid amplitude per joint (rad)",
    )
    parser.add_argument(
        "--frequency", type=nonnegative_float, default=0.25, help="sinusoid frequency (Hz)"
    )
    parser.add_argument(
        "--visual-variant",
        choices=VISUAL_VARIANTS,
        help="override the scenario's visual variant",
    )
    parser.add_argument("--meshcat", action="store_true", help="show the run live in Meshcat")
    parser.add_argument(
        "--record",
        type=Path,
        metavar="FILE.html",
        help="save a Meshcat recording (implies --meshcat)",
    )
    parser.add_argument(
        "--out",
        type=output_folder,
        metavar="DIR",
        help="run folder: config.json, log.mcap, results.json (the run's rate and final "
        "joints) and meshcat.html with --meshcat",
    )
    parser.add_argument(
        "--log-period", type=positive_float, default=1 / 30, help="seconds between logged frames"
    )
    parser.add_argument(
        "--point-clouds",
        action="store_true",
        help="also log each camera's organized cloud on /<camera>/points (it repeats the depth "
        "image; LogReader.point_clouds derives it when it is left out)",
    )
    parser.add_argument(
        "--color",
        action="store_true",
        help="also log each camera's colour image on /<camera>/color (rendering colour "
        "halves the station's real-time rate)",
    )
    parser.add_argument(
        "--realtime",
        type=nonnegative_float,
        default=0.0,
        help="target real-time rate (0 = as fast as possible)",
    )
    return parser.parse_args(argv)


def main(argv=None) -> int:
    args = parse_args(argv)
    try:
        scenario = load_scenario(args.scenario)
    except ScenarioError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    if args.visual_variant:
        scenario.visual_variant = args.visual_variant
    if args.out is not None and args.record is None and args.meshcat:
        args.record = args.out / "meshcat.html"
    meshcat = start_meshcat() if (args.meshcat or args.record) else None
    if meshcat is not None:
        print(f"Meshcat: {meshcat.web_url()}")

    builder = DiagramBuilder()
    station = builder.AddSystem(make_station(scenario, meshcat))
    robot = station.robot_name
    joints = scenario.driver.joints
    motion = builder.AddSystem(
        SinusoidalJointVelocity(np.full(len(joints), args.amplitude), args.frequency)
    )
    builder.Connect(motion.get_output_port(), station.GetInputPort(f"{robot}.velocity_command"))
    logger = None
    if args.out is not None:
        write_run_config(args.out, args)
        try:
            logger = add_mcap_logger(
                builder,
                station,
                args.out / "log.mcap",
                scenario,
                image_period=args.log_period,
                state_period=args.log_period,
                point_clouds=args.point_clouds,
                color=args.color,
            )
        except LoggingError as error:
            print(f"error: {error}", file=sys.stderr)
            return 2
    diagram = builder.Build()
    if logger is not None:
        logger.record_diagram(diagram)

    simulator = Simulator(diagram)
    simulator.set_target_realtime_rate(args.realtime)
    if meshcat is not None and args.record:
        meshcat.StartRecording()
    simulator.Initialize()
    start = time.perf_counter()
    steps = max(1, int(np.ceil(args.duration / PROGRESS_STEP)))
    with tqdm(total=round(args.duration, 3), unit="s", desc="simulating") as bar:
        for k in range(1, steps + 1):
            t = min(k * PROGRESS_STEP, args.duration)
            simulator.AdvanceTo(t)
            bar.update(round(t - bar.n, 3))
    wall = time.perf_counter() - start

    context = station.GetMyContextFromRoot(simulator.get_context())
    q = station.GetOutputPort(f"{robot}.joint_state").Eval(context)[: len(joints)]
    print(f"scenario {scenario.name} ({scenario.visual_variant} visuals)")
    rate = args.duration / wall
    print(f"simulated {args.duration:.2f} s in {wall:.2f} s (real-time factor {rate:.2f})")
    final = ", ".join(f"{n}={v:+.3f}" for n, v in zip(joints, q, strict=True))
    print(f"final joint positions (rad): {final}")
    if args.record:
        print(f"recording: {save_recording(meshcat, args.record)}")
    results = {
        "scenario": scenario.name,
        "simulated_s": args.duration,
        "wall_s": wall,
        "realtime_factor": rate,
        "final_joint_positions": dict(zip(joints, map(float, q), strict=True)),
    }
    if logger is not None:
        path = logger.log.close()
        size = path.stat().st_size / 1e6
        results["log_mb"] = size
        print(f"log: {path} ({size:.1f} MB, {size / args.duration:.1f} MB per simulated second)")
    finish_run(args.out, results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
