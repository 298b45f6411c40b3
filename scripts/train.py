#!/usr/bin/env python3
"""Train an SE3-Pose-Net, SE3-Net or flow baseline on a structdyn data set.

Writes a run folder: config.json, metrics.csv, val.csv, checkpoints/last.pt, loss.png.
`--config cpu` trains small models on 60x80 clouds in minutes on 2 cores; `--config
paper` is the thesis's 240x320, batch 16, lr 1e-4, 100K iterations (for a GPU).

Example:
  python scripts/train.py --model se3posenet --data data/baxter --config cpu --out runs/se3posenet
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import torch

from diagrams.cli import (
    add_config_arguments,
    config_changes,
    nonnegative_float,
    nonnegative_int,
    output_folder,
    positive_float,
    positive_int,
    script_parser,
)
from learned_systems.common.devices import add_device_argument
from learned_systems.common.presets import preset
from learned_systems.common.run_folder import finish_run, results_text, run_folder_problem
from learned_systems.flow.losses import FLOW_BALANCES
from learned_systems.flow.networks import MODELS
from learned_systems.flow.training import (
    PRESETS,
    TRAINED_PARTS,
    TrainConfig,
    train,
)


def data_folder(text: str) -> Path:
    """A data set folder: one holding meta.json."""
    path = Path(text)
    if not (path / "meta.json").is_file():
        raise argparse.ArgumentTypeError(f"{path} is not a data set (no meta.json)")
    return path


def parse_args(argv=None) -> argparse.Namespace:
    """The command line, with the run's `TrainConfig` (the preset with the flags given)
    as `train_config`; a bad argument is a one-line error (exit code 2)."""
    parser = script_parser(__doc__)
    parser.add_argument("--model", choices=sorted(MODELS), required=True)
    parser.add_argument("--data", type=data_folder, required=True, help="data set folder")
    parser.add_argument(
        "--config",
        choices=sorted(PRESETS),
        default="cpu",
        help="the preset (learned_systems.flow.training.PRESETS); each flag below that is "
        "given replaces its value",
    )
    parser.add_argument("--out", type=output_folder, required=True, help="run folder")
    parser.add_argument("--resume", action="store_true", help="continue the run in --out")
    fields = add_config_arguments(
        parser,
        TrainConfig,
        {
            "iterations": positive_int,
            "learning_rate": positive_float,
            "anneal_iterations": nonnegative_int,
            "train_pairs": nonnegative_int,
            "resolution": positive_int,
            "width": positive_int,
            "num_masks": positive_int,
            "schedule_iterations": positive_int,
            "mask_supervision": nonnegative_float,
            "link_flow_centred": None,
            "relative_consistency": None,
            "consistency_into_deltas": None,
            "link_flow_weight": nonnegative_float,
            "flow_balance": sorted(FLOW_BALANCES),
            "local_deltas": None,
            "mask_stride": positive_int,
            "input_fold": positive_int,
            "kinematic_chain": None,
            "mask_mean_centers": None,
            "center_offsets": None,
            "kernel_sizes": positive_int,
            "pose_grid": positive_int,
            "trained": list(TRAINED_PARTS),
            "consistency_weight": nonnegative_float,
        },
    )
    parser.add_argument("--depth-noise", choices=["scaled", "unscaled"])
    parser.add_argument("--association-noise", choices=["9x9", "15x15"])
    parser.add_argument("--seed", type=nonnegative_int, default=0)
    add_device_argument(parser)
    parser.add_argument(
        "--threads",
        type=positive_int,
        help="torch CPU threads (default: torch's; give 1 to each of several runs sharing "
        "the cores, as two threads each spin-wait for one another)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    if problem := run_folder_problem(args.out, args.resume):
        parser.error(problem)
    if args.center_offsets is False and not args.mask_mean_centers:
        parser.error("--no-center-offsets: only with --mask-mean-centers")
    changes = config_changes(args, fields)
    changes |= {"model": args.model, "seed": args.seed}
    changes |= {"depth_noise": args.depth_noise, "association_noise": args.association_noise}
    args.train_config = preset(PRESETS, args.config, **changes, device=args.device)
    return args


def main(argv=None) -> int:
    args = parse_args(argv)
    if args.threads is not None:
        torch.set_num_threads(args.threads)
    config = args.train_config
    start = time.perf_counter()
    try:
        result = train(config, args.data, args.out, resume=args.resume, progress=not args.quiet)
    except ValueError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    result["train_seconds"] = time.perf_counter() - start
    print(results_text(result))
    finish_run(args.out, result)
    return 0


if __name__ == "__main__":
    sys.exit(main())
