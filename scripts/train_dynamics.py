#!/usr/bin/env python3
"""Train a Dynamics-Net (thesis 3.7) on cart-pole sequences from scripts/generate_data.py
--scenario cartpole: an SE3-Pose-Net encoder (K = 3) and a Linear (eq. 3.11) or Recurrent
transition, by open-loop multi-step prediction across each sequence.

Example:
  python scripts/train_dynamics.py --data data/cartpole --transition linear \\
      --iterations 1500 --out runs/dynamics_linear

A second stage can train a transition on a trained encoder, held fixed (with --pose-only,
on the encoder's poses of the training split, encoded once):
  python scripts/train_dynamics.py --data data/cartpole --encoder-from \\
      runs/warmup/checkpoints/iteration_001600.pt --freeze-encoder --warmup-iterations 0 ...

The run folder (learned_systems.dynamics.training) holds config.json, metrics.csv (losses
per iteration, validation every --val-every, with the masks' split of the true labels),
loss.png, checkpoints/last.pt and iteration_N.pt at each validation, and, at the end,
pose_space.png (the learned pose dimensions against the true cart position and pole
angle, thesis Fig. 3.12) with the fits' R^2 in results.json. `--resume` with the same
command continues a stopped run exactly from its last.pt.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch

from diagrams.cli import (
    add_config_arguments,
    config_changes,
    existing_file,
    nonnegative_float,
    nonnegative_int,
    output_folder,
    positive_float,
    positive_int,
    script_parser,
)
from diagrams.data.format import DatasetError
from learned_systems.common.checkpoints import load_dynamics_net
from learned_systems.common.devices import device_argument
from learned_systems.common.run_folder import finish_run, results_text, run_folder_problem
from learned_systems.common.se3 import PARAMETER_SIZES
from learned_systems.dynamics.networks import (
    TRANSITIONS,
    DynamicsNet,
    DynamicsNetConfig,
    checked_window,
)
from learned_systems.dynamics.training import DynamicsTrainConfig, train_dynamics
from learned_systems.flow.datasets import Sequences

ENCODER_FIELDS = ("num_masks", "width", "fc_width", "se3_kind", "static_background", "pose_origin")
"""The DynamicsNetConfig fields --encoder-from takes from its checkpoint."""


MODEL_FIELDS = {
    "transition": sorted(TRANSITIONS),
    "width": positive_int,
    "hidden": positive_int,
    "acceleration_scale": nonnegative_float,
    "num_masks": positive_int,
    "warmup_iterations": nonnegative_int,
    "encoder_flow_weight": nonnegative_float,
    "gamma_every": positive_int,
    "se3_kind": sorted(PARAMETER_SIZES),
    "static_background": None,
    "detach_anchor": None,
    "transition_pose_weight": nonnegative_float,
    "residual_part_weight": nonnegative_float,
    "residual_part_start": nonnegative_int,
    "mask_supervision": nonnegative_float,
    "blend_with_labels": None,
    "pose_init_std": nonnegative_float,
}
"""The DynamicsNetConfig fields the command line sets (`add_config_arguments`: a flag
each, its help the field's docstring)."""


TRAIN_FIELDS = {
    "iterations": positive_int,
    "batch_size": positive_int,
    "learning_rate": positive_float,
    "val_every": positive_int,
    "seed": nonnegative_int,
    "freeze_encoder": None,
    "pose_only": None,
    "window": positive_int,
    "device": device_argument,
}
"""The DynamicsTrainConfig fields the command line sets."""


def parse_args(argv=None) -> argparse.Namespace:
    parser = script_parser(__doc__)
    parser.add_argument(
        "--data",
        type=Path,
        nargs="+",
        required=True,
        help="one data set, or several of the same scene and camera trained on as one "
        "(their splits joined in the order given: the validation batch is the first 32 "
        "validation sequences)",
    )
    add_config_arguments(parser, DynamicsTrainConfig, TRAIN_FIELDS, DynamicsTrainConfig())
    add_config_arguments(parser, DynamicsNetConfig, MODEL_FIELDS, DynamicsNetConfig())
    parser.add_argument(
        "--encoder-from",
        type=existing_file,
        help="start the encoder (weights and sharpening schedule) from this Dynamics-Net "
        f"checkpoint, with its {', '.join(ENCODER_FIELDS)}",
    )
    parser.add_argument("--threads", type=positive_int, default=2, help="torch CPU threads")
    parser.add_argument("--out", type=output_folder, required=True)
    parser.add_argument("--resume", action="store_true", help="continue the run in --out")
    args = parser.parse_args(argv)
    args.model_changes = config_changes(args, list(MODEL_FIELDS))
    warmup = args.model_changes.get("warmup_iterations", DynamicsNetConfig.warmup_iterations)
    if args.freeze_encoder and (args.encoder_from is None or warmup):
        parser.error("--freeze-encoder needs --encoder-from and --warmup-iterations 0")
    if args.pose_only and not args.freeze_encoder:
        parser.error("--pose-only needs --freeze-encoder")
    if args.window is not None and not args.pose_only:
        parser.error("--window needs --pose-only")
    if problem := run_folder_problem(args.out, args.resume):
        parser.error(problem)
    return args


def build_model(args: argparse.Namespace) -> DynamicsNet:
    """The DynamicsNet of the command line, its encoder from --encoder-from if given (the
    encoder's fields from that checkpoint; ValueError if it is not a Dynamics-Net's)."""
    fields = dict(args.model_changes)
    if args.encoder_from is None:
        return DynamicsNet(DynamicsNetConfig(**fields))
    source = load_dynamics_net(args.encoder_from)
    fields.update({f: getattr(source.config, f) for f in ENCODER_FIELDS})
    model = DynamicsNet(DynamicsNetConfig(**fields))
    model.encoder.load_state_dict(source.encoder.state_dict())
    if args.freeze_encoder:
        model.encoder.requires_grad_(False)
    return model


def main(argv=None) -> int:
    args = parse_args(argv)
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    try:
        frames = Sequences(args.data, "train").frames
        checked_window(args.window, frames)  # before the encoding pass, not after
    except DatasetError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    except ValueError as error:
        print(f"error: --{error}", file=sys.stderr)
        return 2
    try:
        model = build_model(args)
    except (OSError, ValueError) as error:
        print(f"error: --encoder-from: {error}", file=sys.stderr)
        return 2
    config = DynamicsTrainConfig(**config_changes(args, list(TRAIN_FIELDS)))
    # config.json (RunFolder.write_config writes paths as strings): one data set unlisted,
    # as a single --data always was
    command = {**vars(args), "data": args.data[0] if len(args.data) == 1 else args.data}
    try:
        results = train_dynamics(model, args.data, args.out, config, args.resume, command)
    except ValueError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(results_text(results))
    finish_run(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
