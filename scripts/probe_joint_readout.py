#!/usr/bin/env python3
"""Can an encoder of the SE3-Pose-Nets' kind read the joint angles from one cloud? Trains
a supervised probe (the encoder's conv trunk and pooled FC head, the true joint angles as
targets) on a data set and prints each joint's validation RMSE beside its spread.

Writes a run folder: config.json, metrics.csv, val.csv, checkpoints/last.pt (the probe),
readout.png, results.json.

Example:
  python scripts/probe_joint_readout.py --data data/baxter_r08 --out runs/readout
"""

from __future__ import annotations

import sys
from pathlib import Path

from diagrams.cli import nonnegative_int, output_folder, positive_int, script_parser
from learned_systems.common.devices import add_device_argument
from learned_systems.common.run_folder import finish_run
from learned_systems.flow.readout import ReadoutConfig, train_joint_readout


def main(argv=None) -> int:
    parser = script_parser(__doc__)
    defaults = ReadoutConfig()
    parser.add_argument("--data", type=Path, required=True, help="data set folder")
    parser.add_argument("--out", type=output_folder, required=True, help="run folder")
    parser.add_argument("--iterations", type=positive_int, default=defaults.iterations)
    parser.add_argument(
        "--resolution", type=positive_int, nargs=2, metavar=("H", "W"), default=defaults.resolution
    )
    parser.add_argument(
        "--width", type=positive_int, default=defaults.width, help="first conv channels"
    )
    parser.add_argument("--seed", type=nonnegative_int, default=defaults.seed)
    add_device_argument(parser, defaults.device)
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    if (args.out / "checkpoints" / "last.pt").exists():
        parser.error(f"--out: {args.out} already holds a readout run; give another folder")
    try:
        config = ReadoutConfig(
            resolution=tuple(args.resolution),
            width=args.width,
            iterations=args.iterations,
            seed=args.seed,
            device=args.device,
        )
        result = train_joint_readout(config, args.data, args.out, progress=not args.quiet)
    except ValueError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(f"{'joint':<12} {'RMSE (deg)':>10} {'spread (deg)':>12}")
    for name, rmse in result["rmse_deg"].items():
        print(f"{name:<12} {rmse:>10.2f} {result['spread_deg'][name]:>12.2f}")
    print(f"{result['train_seconds']:.0f} s of training")
    finish_run(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
