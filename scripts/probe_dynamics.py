#!/usr/bin/env python3
"""Probe cart-pole Dynamics-Nets against the plant, in each model's own pose space
(learned_systems.dynamics.diagnostics): how the predicted poses answer a constant force
from rest (gain and direction against the plant's), the force under which each holds the
pole still at each tilt (against the plant's: where a model's is zero, MPPI balances the
pole), and, with --log, the open-loop prediction error along the states a closed loop
visited.

Example (why a model that predicts does not balance):
  python scripts/probe_dynamics.py --log runs/table33_balance/recurrent_0.mcap \
      --out runs/cartpole/probe
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from diagrams.cartpole.scene import angle_from_upright, upright_state
from diagrams.cli import (
    existing_file,
    nonnegative_float,
    output_folder,
    positive_float,
    positive_int,
    script_parser,
)
from diagrams.sim.meshcat_tools import write_run_config
from learned_systems.common.checkpoints import CheckpointError, load_dynamics_net
from learned_systems.common.run_folder import finish_run
from learned_systems.dynamics.cartpole_control import CameraPoses
from learned_systems.dynamics.diagnostics import (
    errors_along,
    force_response,
    holding_forces,
    logged_loop,
    window_start,
)
from learned_systems.dynamics.networks import SHIPPED_DYNAMICS_NET, SHIPPED_RECURRENT_DYNAMICS_NET

REPORTED_STEPS = (5, 10, 15)
HOLDING_FORCES = np.arange(-100.0, 101.0, 5.0)
"""N, searched for the holding forces."""
HOLDING_STEPS = 5


def parse_args(argv=None) -> argparse.Namespace:
    p = script_parser(__doc__)
    p.add_argument(
        "--checkpoint",
        type=existing_file,
        nargs="+",
        default=[SHIPPED_DYNAMICS_NET, SHIPPED_RECURRENT_DYNAMICS_NET],
        help="Dynamics-Nets (default: the shipped Linear and Recurrent ones)",
    )
    p.add_argument("--force", type=positive_float, default=50.0, help="N, applied as + and -")
    p.add_argument("--steps", type=positive_int, default=15, help="steps of 0.02 s")
    p.add_argument(
        "--start-deg",
        type=float,
        nargs="+",
        default=[-8.0, 8.0],
        help="pole angles from upright of the starts at rest",
    )
    p.add_argument(
        "--hold-deg",
        type=float,
        nargs="+",
        default=[-15.0, -10.0, -5.0, 0.0, 5.0, 10.0, 15.0],
        help="pole angles from upright at which the holding forces are found",
    )
    p.add_argument("--log", type=existing_file, help="a cart-pole run's MCAP log")
    p.add_argument(
        "--times", type=nonnegative_float, nargs="+", default=[0.2, 0.5, 1.0, 1.5], help="s"
    )
    p.add_argument("--out", type=output_folder, metavar="DIR", help="run folder")
    return p.parse_args(argv)


def main(argv=None) -> int:
    args = parse_args(argv)
    starts = [upright_state() + np.array([0.0, np.deg2rad(d), 0.0, 0.0]) for d in args.start_deg]
    loop = logged_loop(args.log) if args.log else None
    try:  # a window past the log's end is refused before any model runs
        for time_s in args.times if loop is not None else []:
            window_start(time_s, len(loop[0]), args.steps)
    except ValueError as error:
        print(f"error: --times: {error}", file=sys.stderr)
        return 2
    if args.out is not None:
        write_run_config(args.out, args)
    results, shown = {}, [s for s in REPORTED_STEPS if s <= args.steps] or [args.steps]
    for path in args.checkpoint:
        try:
            model = load_dynamics_net(path).eval()
        except CheckpointError as error:
            print(f"error: {error}", file=sys.stderr)
            return 2
        camera = CameraPoses(model)
        response = force_response(model, starts, args.force, args.steps, camera)
        results[str(path)] = {"force_response": response}
        print(f"{path}: the poses' answer to ±{args.force:g} N against the plant's")
        for degrees, row in zip(args.start_deg, response, strict=True):
            cells = "  ".join(
                f"step {s}: gain {row['ratio'][s - 1]:.2f} cos {row['cosine'][s - 1]:.3f}"
                for s in shown
            )
            print(f"  from {degrees:+.0f}° at rest  {cells}")
        holding = holding_forces(model, args.hold_deg, HOLDING_FORCES, HOLDING_STEPS, camera)
        results[str(path)]["holding_forces"] = holding
        print(f"  the force holding the pole still over {HOLDING_STEPS} steps, model / plant")
        for row in holding:
            print(
                f"  at {row['angle_deg']:+.0f}°: {row['model_force']:+.0f} N / "
                f"{row['plant_force']:+.0f} N"
            )
        if loop is not None:
            along = errors_along(model, *loop, args.times, args.steps, camera)
            results[str(path)]["errors_along"] = along
            print(f"  along {args.log}: open-loop error / encoded motion")
            for row in along:
                angle = np.rad2deg(angle_from_upright(row["state"][1]))
                cells = "  ".join(f"step {s}: {row['relative_error'][s - 1]:.2f}" for s in shown)
                print(f"  t = {row['time_s']:.1f} s ({angle:+.0f}°)  {cells}")
    finish_run(args.out, results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
