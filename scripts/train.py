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
import json
import sys
import time
from pathlib import Path

import torch

from diagrams.cli import (
    nonnegative_float,
    nonnegative_int,
    output_folder,
    positive_float,
    positive_int,
    script_parser,
)
from learned_systems.common.presets import preset
from learned_systems.common.run_folder import run_folder_problem
from learned_systems.flow.losses import FLOW_BALANCES
from learned_systems.flow.networks import MODELS
from learned_systems.flow.training import PRESETS, TRAINED_PARTS, device_argument, train


def data_folder(text: str) -> Path:
    """A data set folder: one holding meta.json."""
    path = Path(text)
    if not (path / "meta.json").is_file():
        raise argparse.ArgumentTypeError(f"{path} is not a data set (no meta.json)")
    return path


def main(argv=None) -> int:
    parser = script_parser(__doc__)
    parser.add_argument("--model", choices=sorted(MODELS), required=True)
    parser.add_argument("--data", type=data_folder, required=True, help="data set folder")
    parser.add_argument("--config", choices=sorted(PRESETS), default="cpu")
    parser.add_argument("--out", type=output_folder, required=True, help="run folder")
    parser.add_argument("--resume", action="store_true", help="continue the run in --out")
    parser.add_argument("--iterations", type=positive_int, help="override the preset's iterations")
    parser.add_argument(
        "--learning-rate", type=positive_float, help="override the preset's Adam lr"
    )
    parser.add_argument(
        "--anneal-iterations",
        type=nonnegative_int,
        help="the learning rate falls linearly to 1%% of itself over the last N iterations "
        "(default 0: constant)",
    )
    parser.add_argument(
        "--train-pairs", type=positive_int, help="use only the first N training pairs"
    )
    parser.add_argument(
        "--resolution",
        type=positive_int,
        nargs=2,
        metavar=("H", "W"),
        help="override the preset's input resolution (must divide the stored images evenly)",
    )
    parser.add_argument(
        "--width", type=positive_int, help="override the first conv layer's channels"
    )
    parser.add_argument("--num-masks", type=positive_int, help="K (8 for the Baxter, 3 for boxes)")
    parser.add_argument(
        "--schedule-iterations",
        type=positive_int,
        help="the run length the sharpening schedule is stretched to (see TrainConfig)",
    )
    parser.add_argument(
        "--mask-supervision",
        type=nonnegative_float,
        help="weight of the masks' cross-entropy against the simulator's link labels "
        "(0: the thesis's unsupervised masks; see TrainConfig)",
    )
    parser.add_argument(
        "--link-flow-centred",
        action="store_true",
        help="the link loss on each link's flow less its mean: its turn about its centroid "
        "(ours; with --link-flow-weight)",
    )
    parser.add_argument(
        "--relative-consistency",
        action="store_true",
        help="each part's pose-consistency error divided by its own predicted motion (ours; "
        "see losses.pose_consistency_loss)",
    )
    parser.add_argument(
        "--consistency-into-deltas",
        action="store_true",
        help="the pose-consistency gradient also trains the transition's deltas (the "
        "authors' code's default; the thesis: none into the deltas)",
    )
    parser.add_argument(
        "--link-flow-weight",
        type=nonnegative_float,
        help="weight of the flow error of each moving link relative to its own motion, every "
        "link alike (ours; uses the link labels in training; default 0; see TrainConfig)",
    )
    parser.add_argument(
        "--flow-balance",
        choices=sorted(FLOW_BALANCES),
        help="points: the thesis's flow loss over the batch's moving points; pairs: every "
        "pair weighs the same (see TrainConfig)",
    )
    parser.add_argument(
        "--local-deltas",
        action="store_true",
        help="SE3-Pose-Nets: the transition predicts each pose's change in that pose's own "
        "frame (the authors' local_delta_se3; see ModelConfig)",
    )
    parser.add_argument(
        "--mask-stride",
        type=positive_int,
        help="decode the masks at 1/N of the input resolution, then upsample them "
        "(a power of 2; default 1; see ModelConfig)",
    )
    parser.add_argument(
        "--input-fold",
        type=positive_int,
        help="fold N x N pixel blocks into channels before the first conv, so that the "
        "network runs at 1/N of --resolution and sees every pixel (default 1; see ModelConfig)",
    )
    parser.add_argument(
        "--kinematic-chain",
        action="store_true",
        help="SE3-Pose-Nets: each link's pose predicted relative to the one before it (the "
        "authors' use_kinchain; see ModelConfig)",
    )
    parser.add_argument(
        "--mask-mean-centers",
        action="store_true",
        help="SE3-Pose-Nets: each pose's translation is its mask's mean point plus the "
        "predicted offset (the authors' pose_center predwmaskmean; see ModelConfig)",
    )
    parser.add_argument(
        "--no-center-offsets",
        action="store_true",
        help="with --mask-mean-centers: no predicted offset, each pose's translation is its "
        "mask's mean point exactly (see ModelConfig.center_offsets)",
    )
    parser.add_argument(
        "--kernel-sizes",
        type=positive_int,
        nargs=5,
        metavar="K",
        help="the conv encoder's kernel size per stage (default 3 3 3 3 3; the authors' "
        "pose encoder: 9 7 5 3 3)",
    )
    parser.add_argument(
        "--trained",
        choices=list(TRAINED_PARTS),
        help="the parameters trained: all (default); or the mask decoder alone, the rest "
        "frozen (a fine-tune of the masks, say to a new --mask-stride); or the encoder's "
        "first conv alone (a folded export learning its new pixels; see TrainConfig)",
    )
    parser.add_argument(
        "--consistency-weight",
        type=nonnegative_float,
        help="weight of the pose-consistency term L_p (summed over each pose's 12 entries; "
        "default 10, the thesis's; the authors' code averages over the entries and halves: "
        "their 10 is 10/24 here; see losses.pose_consistency_loss)",
    )
    parser.add_argument("--depth-noise", choices=["scaled", "unscaled"])
    parser.add_argument("--association-noise", choices=["9x9", "15x15"])
    parser.add_argument("--seed", type=nonnegative_int, default=0)
    parser.add_argument(
        "--device",
        type=device_argument,
        default="auto",
        help="auto (CUDA if available), cpu or cuda",
    )
    parser.add_argument(
        "--threads",
        type=positive_int,
        help="torch CPU threads (default: torch's; give 1 to each of several runs sharing "
        "the cores, as two threads each spin-wait for one another)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    if args.threads is not None:
        torch.set_num_threads(args.threads)
    if problem := run_folder_problem(args.out, args.resume):
        parser.error(problem)
    changes = {
        "model": args.model,
        "seed": args.seed,
        "depth_noise": args.depth_noise,
        "association_noise": args.association_noise,
    }
    for name in (
        "iterations",
        "learning_rate",
        "anneal_iterations",
        "train_pairs",
        "width",
        "num_masks",
        "schedule_iterations",
        "mask_supervision",
        "consistency_weight",
        "link_flow_weight",
        "flow_balance",
        "mask_stride",
        "input_fold",
        "trained",
    ):
        if getattr(args, name) is not None:
            changes[name] = getattr(args, name)
    for name in (
        "local_deltas",
        "kinematic_chain",
        "mask_mean_centers",
        "consistency_into_deltas",
        "relative_consistency",
        "link_flow_centred",
    ):
        if getattr(args, name):
            changes[name] = True
    if args.no_center_offsets:
        if not args.mask_mean_centers:
            parser.error("--no-center-offsets: only with --mask-mean-centers")
        changes["center_offsets"] = False
    if args.resolution is not None:
        changes["resolution"] = tuple(args.resolution)
    if args.kernel_sizes is not None:
        changes["kernel_sizes"] = tuple(args.kernel_sizes)
    config = preset(PRESETS, args.config, **changes, device=args.device)
    start = time.perf_counter()
    try:
        result = train(config, args.data, args.out, resume=args.resume, progress=not args.quiet)
    except ValueError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    result["train_seconds"] = time.perf_counter() - start
    (args.out / "result.json").write_text(json.dumps(result, indent=1))
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
