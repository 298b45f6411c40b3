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
      runs/warmup/checkpoints/iteration_001600.pt --freeze-encoder --warmup 0 ...

The run folder holds config.json, metrics.csv (losses per iteration, validation every
--val-every, with the masks' split of the true labels), loss.png, checkpoints/last.pt and
iteration_N.pt at each validation, and, at the end, pose_space.png (the learned
pose dimensions against the true cart position and pole angle, thesis Fig. 3.12) with
the fits' R^2 in results.json.
"""

from __future__ import annotations

import argparse
import dataclasses as dc
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from diagrams.cli import (
    existing_file,
    nonnegative_float,
    nonnegative_int,
    output_folder,
    positive_float,
    positive_int,
    script_parser,
)
from diagrams.data_format import DatasetError
from learned_systems.checkpoints import load_dynamics_net, save_dynamics_net
from learned_systems.datasets import Sequences
from learned_systems.dynamics_nets import (
    TRANSITIONS,
    DynamicsNet,
    DynamicsNetConfig,
    checked_window,
    mask_weights_by_label,
    multi_step_error,
    open_loop,
    pose_prediction_loss,
    pose_space_fit,
    random_windows,
)
from learned_systems.se3 import PARAMETER_SIZES
from learned_systems.training import CsvLog

METRIC_FIELDS = [
    "iteration",
    "wall_s",
    "loss",
    "encoder_flow_loss",
    "flow_loss",
    "pose_loss",
    "transition_pose_loss",
    "residual_part_loss",
    "mask_loss",
    "val_encoder_flow_loss",
    "val_flow_loss",
    "val_masks",
]
"""metrics.csv, a row per iteration (the flow and pose losses empty during the warm-up,
the validation ones but every --val-every; val_masks says, per true label, its pixels'
largest mean weight on a mask and which mask: "background 1.00@0 cart 0.98@1 ...")."""

ENCODER_FIELDS = ("num_masks", "width", "fc_width", "se3_kind", "static_background", "pose_origin")
"""The DynamicsNetConfig fields --encoder-from takes from its checkpoint."""


MODEL_OPTIONS = [
    # flag, DynamicsNetConfig field, help, extra add_argument keywords
    ("--transition", "transition", "the pose-space transition", {"choices": sorted(TRANSITIONS)}),
    ("--width", "width", "encoder width", {"type": positive_int}),
    (
        "--hidden",
        "hidden",
        "width of the transition's MLP layers (and GRU)",
        {"type": positive_int},
    ),
    (
        "--acceleration-scale",
        "acceleration_scale",
        "the Linear transition's c in a = c (w u + b) (1: the thesis's eq. 3.11)",
        {},
    ),
    ("--num-masks", "num_masks", "K", {"type": positive_int}),
    (
        "--warmup",
        "warmup_iterations",
        "iterations on the encoder flow loss alone before the transition's losses join",
        {},
    ),
    ("--encoder-flow-weight", "encoder_flow_weight", "weight of the encoder flow loss", {}),
    (
        "--gamma-every",
        "gamma_every",
        "iterations per +1 on the mask-sharpening exponent",
        {"type": positive_int},
    ),
    (
        "--se3-kind",
        "se3_kind",
        "the poses' parameterisation (axis_angle: the thesis's)",
        {"choices": sorted(PARAMETER_SIZES)},
    ),
    ("--static-background", "static_background", "mask 0 is the background, at rest", {}),
    (
        "--detach-anchor",
        "detach_anchor",
        "the predictions' flow loss does not reach the anchor frame's masks and pose",
        {},
    ),
    (
        "--transition-pose-weight",
        "transition_pose_weight",
        "weight of the transition's loss on predicting the encoded poses",
        {},
    ),
    (
        "--residual-part-weight",
        "residual_part_weight",
        "weight of the loss fitting the last pose to what the previous one leaves unexplained",
        {},
    ),
    (
        "--residual-part-start",
        "residual_part_start",
        "iteration from which the residual-part loss applies",
        {},
    ),
    (
        "--mask-supervision",
        "mask_supervision",
        "weight of a cross-entropy of the anchor frame's masks against the simulator's labels",
        {},
    ),
    (
        "--blend-with-labels",
        "blend_with_labels",
        "the flow losses move the anchor's points by the simulator's labels, not the masks",
        {},
    ),
    ("--pose-init-std", "pose_init_std", "std of the pose head's initial weights", {}),
]
"""The model's options: defaults and types from DynamicsNetConfig (a bool is a
--flag / --no-flag pair)."""

OPTION_TYPES = {int: nonnegative_int, float: nonnegative_float}
"""The checked argparse type of each numeric DynamicsNetConfig field's type: counts and
weights are 0 or more (`positive_int` where a field says so in its extra keywords)."""


def parse_args(argv=None) -> argparse.Namespace:
    parser = script_parser(__doc__)
    parser.add_argument("--data", type=Path, required=True)
    parser.add_argument("--iterations", type=positive_int, default=1500)
    parser.add_argument("--batch-size", type=positive_int, default=8, help="sequences per step")
    parser.add_argument("--lr", type=positive_float, default=1e-3)
    for flag, field, help_text, extra in MODEL_OPTIONS:
        default = getattr(DynamicsNetConfig, field)
        if isinstance(default, bool):
            extra = {"action": argparse.BooleanOptionalAction, **extra}
        elif "choices" not in extra:
            extra = {"type": OPTION_TYPES[type(default)], **extra}
        parser.add_argument(flag, dest=field, default=default, help=help_text, **extra)
    parser.add_argument(
        "--encoder-from",
        type=existing_file,
        help="start the encoder (weights and sharpening schedule) from this Dynamics-Net "
        f"checkpoint, with its {', '.join(ENCODER_FIELDS)}",
    )
    parser.add_argument(
        "--freeze-encoder",
        action="store_true",
        help="train the transition only, on the --encoder-from encoder's poses and masks "
        "(held in eval mode); needs --warmup 0",
    )
    parser.add_argument(
        "--pose-only",
        action="store_true",
        help="with --freeze-encoder: encode the training split once and train the transition "
        "on its pose predictions alone (transition_pose_loss; no images per iteration)",
    )
    parser.add_argument(
        "--window",
        type=positive_int,
        metavar="W",
        help="with --pose-only: train on runs of W consecutive frames from random starts "
        "(W - 2 predicted steps; MPPI's horizon + 2) instead of whole sequences",
    )
    parser.add_argument("--val-every", type=positive_int, default=250)
    parser.add_argument("--seed", type=nonnegative_int, default=0)
    parser.add_argument("--threads", type=positive_int, default=2, help="torch CPU threads")
    parser.add_argument("--out", type=output_folder, required=True)
    args = parser.parse_args(argv)
    if args.freeze_encoder and (args.encoder_from is None or args.warmup_iterations):
        parser.error("--freeze-encoder needs --encoder-from and --warmup 0")
    if args.pose_only and not args.freeze_encoder:
        parser.error("--pose-only needs --freeze-encoder")
    if args.window is not None and not args.pose_only:
        parser.error("--window needs --pose-only")
    return args


@torch.no_grad()
def encode_split(model: DynamicsNet, data: Sequences) -> tuple[torch.Tensor, torch.Tensor]:
    """(poses (N, T, P), the transition's controls (N, T − 1, m)) of every sequence."""
    poses, controls = [], []
    model.eval()
    for batch in tqdm(torch.utils.data.DataLoader(data, 64), desc="encoding", unit="batch"):
        b, t = batch["clouds"].shape[:2]
        poses.append(model.encode(batch["clouds"].flatten(0, 1))[0].view(b, t, -1))
        controls.append(model.scaled_controls(batch["controls"]))
    return torch.cat(poses), torch.cat(controls)


def build_model(args: argparse.Namespace) -> DynamicsNet:
    """The DynamicsNet of the command line, its encoder from --encoder-from if given (the
    encoder's fields from that checkpoint; ValueError if it is not a Dynamics-Net's)."""
    fields = {field: getattr(args, field) for _, field, _, _ in MODEL_OPTIONS}
    if args.encoder_from is None:
        return DynamicsNet(DynamicsNetConfig(**fields))
    source = load_dynamics_net(args.encoder_from)
    fields.update({f: getattr(source.config, f) for f in ENCODER_FIELDS})
    model = DynamicsNet(DynamicsNetConfig(**fields))
    model.encoder.load_state_dict(source.encoder.state_dict())
    if args.freeze_encoder:
        model.encoder.requires_grad_(False)
    return model


def mask_summary(weights: dict) -> str:
    """mask_weights_by_label's {label: [weight per mask]} as "label w@k ..." with each
    label's largest weight and its mask."""
    return " ".join(f"{name} {max(w):.2f}@{int(np.argmax(w))}" for name, w in weights.items())


def plot_pose_space(fit: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    P, J = fit["_arrays"]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    angle = (J[:, 1] + np.pi) % (2 * np.pi) - np.pi
    for name in ("pole_sin", "pole_cos"):
        d = fit[name]["best_dim"]
        axes[0].scatter(
            np.degrees(angle),
            P[:, d],
            s=2,
            label=f"pose dim {d} (|r| {fit[name]['best_corr']:.2f} with {name})",
        )
    axes[0].set_xlabel("true pole angle (deg, 0 = hanging)")
    axes[0].set_ylabel("learned pose value")
    axes[0].legend(fontsize=7)
    d = fit["cart_x"]["best_dim"]
    axes[1].scatter(J[:, 0], P[:, d], s=2)
    axes[1].set_xlabel("true cart x (m)")
    axes[1].set_ylabel(f"learned pose dim {d} (|r| {fit['cart_x']['best_corr']:.2f})")
    fig.suptitle("learned pose space against the true state (thesis Fig. 3.12)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def no_motion_loss(batch: dict, anchor: int = 1) -> float:
    """The flow loss of predicting no motion on the frames the transition predicts (2..T-1):
    the level a model must beat."""
    from learned_systems.losses import normalized_3d_loss

    flows, valid = batch["flows"][:, 2:], batch["clouds"][:, anchor, 2] > 0
    zero = torch.zeros_like(flows[:, 0])
    return float(
        torch.stack([normalized_3d_loss(zero, flows[:, i], valid) for i in range(flows.shape[1])])
        .mean()
        .item()
    )


def plot_losses(rows: list[dict], path: Path, no_motion: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    it = [r["iteration"] for r in rows]
    nan = float("nan")
    for key, label in (
        ("flow_loss", "flow loss (train)"),
        ("encoder_flow_loss", "encoder flow loss (train)"),
        ("pose_loss", "pose consistency (train)"),
        ("transition_pose_loss", "transition pose prediction (train)"),
    ):
        ax.semilogy(it, [max(r.get(key, nan), 1e-9) for r in rows], lw=0.6, label=label)
    for key, label in (
        ("val_flow_loss", "flow loss (val)"),
        ("val_encoder_flow_loss", "encoder flow loss (val)"),
    ):
        val = [(r["iteration"], r[key]) for r in rows if r.get(key) is not None]
        if val:
            ax.semilogy(*zip(*val, strict=True), "o-", label=label)
    ax.axhline(no_motion, color="k", ls="--", lw=0.8, label="no motion (val)")
    ax.set_xlabel("iteration")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv=None) -> int:
    args = parse_args(argv)
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    try:
        train, val = Sequences(args.data, "train"), Sequences(args.data, "val")
    except DatasetError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    try:
        checked_window(args.window, train.frames)  # before the encoding pass, not after
    except ValueError as error:
        print(f"error: --{error}", file=sys.stderr)
        return 2
    try:
        model = build_model(args)
    except (OSError, ValueError) as error:
        print(f"error: --encoder-from: {error}", file=sys.stderr)
        return 2
    config = model.config
    trained = [p for p in model.parameters() if p.requires_grad]
    optimizer = torch.optim.Adam(trained, lr=args.lr)
    args.out.mkdir(parents=True, exist_ok=True)
    resolved = {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(args).items()}
    resolved["model"] = dc.asdict(config)
    (args.out / "config.json").write_text(json.dumps(resolved, indent=2))
    generator = torch.Generator().manual_seed(args.seed)
    loader = torch.utils.data.DataLoader(
        train, args.batch_size, shuffle=True, generator=generator, drop_last=True
    )
    val_batch = next(iter(torch.utils.data.DataLoader(val, 32)))
    no_motion = no_motion_loss(val_batch)
    (args.out / "metrics.csv").unlink(missing_ok=True)
    metrics = CsvLog(args.out / "metrics.csv", METRIC_FIELDS)
    rows, start = [], time.perf_counter()
    batches = iter(loader)
    encoded = encode_split(model, train) if args.pose_only else None
    bar = tqdm(range(args.iterations), desc=f"dynamics-net ({args.transition})", unit="it")
    for iteration in bar:
        model.train()
        if args.freeze_encoder:
            model.encoder.eval()
        if encoded is not None:
            poses, controls = random_windows(*encoded, args.batch_size, args.window, generator)
            prediction = pose_prediction_loss(open_loop(model.transition, poses, controls), poses)
            losses = {"transition_pose_loss": prediction, "loss": prediction}
        else:
            try:
                batch = next(batches)
            except StopIteration:
                batches = iter(loader)
                batch = next(batches)
            losses = model.sequence_losses(
                batch,
                warmup=iteration < config.warmup_iterations,
                residual_part=iteration >= config.residual_part_start,
            )
        optimizer.zero_grad()
        losses["loss"].backward()
        optimizer.step()
        if not args.freeze_encoder:  # a frozen encoder's masks stay as trained
            model.sharpener.step()
        row = {"iteration": iteration + 1, "wall_s": time.perf_counter() - start}
        row.update({k: v.item() for k, v in losses.items()})
        if (iteration + 1) % args.val_every == 0 or iteration + 1 == args.iterations:
            model.eval()
            with torch.no_grad():
                val_losses = model.sequence_losses(val_batch)
            row["val_flow_loss"] = val_losses["flow_loss"].item()
            row["val_encoder_flow_loss"] = val_losses["encoder_flow_loss"].item()
            row["val_masks"] = mask_summary(mask_weights_by_label(model, val_batch))
            for name in ("last.pt", f"iteration_{iteration + 1:06d}.pt"):
                save_dynamics_net(args.out / "checkpoints" / name, model, iteration + 1, optimizer)
            bar.write(
                f"iteration {iteration + 1}: val {val_losses['flow_loss'].item():.4f} "
                f"encoder {row['val_encoder_flow_loss']:.4f} masks {row['val_masks']}"
            )
        rows.append(row)
        metrics.write(row)
        bar.set_postfix_str(
            " ".join(
                f"{key.removesuffix('_loss').replace('_', ' ')} {row[key]:.4f}"
                for key in ("flow_loss", "encoder_flow_loss", "transition_pose_loss")
                if key in row
            )
        )
    plot_losses(rows, args.out / "loss.png", no_motion)
    model.eval()
    fit = pose_space_fit(model, val)
    plot_pose_space(fit, args.out / "pose_space.png")
    results = {
        "iterations": args.iterations,
        "wall_s": rows[-1]["wall_s"],
        "final_train_flow_loss": rows[-1].get("flow_loss"),
        "final_val_flow_loss": rows[-1].get("val_flow_loss"),
        "final_val_encoder_flow_loss": rows[-1].get("val_encoder_flow_loss"),
        "val_no_motion_flow_loss": no_motion,
        "pose_space_fit": {k: v for k, v in fit.items() if not k.startswith("_")},
        "mask_weights_by_label": mask_weights_by_label(model, val_batch),
    }
    if args.pose_only:  # the transition's open-loop error on the encoded validation split
        error = multi_step_error(model.transition, *encode_split(model, val))
        results["val_pose_error_by_step"] = error.tolist()
    (args.out / "results.json").write_text(json.dumps(results, indent=2))
    print(json.dumps(results, indent=2))
    print(f"run folder: {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
