#!/usr/bin/env python3
"""Generate a data set of depth images with exact ground-truth flow: Baxter right-arm
motions (SE3-Pose-Nets, thesis 3.5.1) or pushed boxes (SE3-Nets, thesis 2.3.1).

Resumable: run the same command again after an interruption and only the missing
sequences are generated (byte-identical to an uninterrupted run); a larger --frames
extends the set. Deterministic for a given --seed, whatever --workers (more than one runs
the sequences as Ray workers: a local Ray, or the cluster --ray-address names).

Example:
  python scripts/generate_data.py --scenario baxter --frames 20000 --out data/baxter --workers 2
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from diagrams.cli import (
    add_config_arguments,
    config_changes,
    fraction,
    nonnegative_float,
    nonnegative_int,
    output_folder,
    positive_float,
    positive_int,
    ray_address,
    script_parser,
)
from diagrams.cluster import RAY_ADDRESS_HELP, ClusterError, connect
from diagrams.data.common import DATA_SCENARIOS, ArmMotionConfig, DatasetConfig
from diagrams.data.format import DatasetError, read_meta
from diagrams.data.generation import generate_dataset
from diagrams.sim.scenarios import VISUAL_VARIANTS


def parse_args(argv=None):
    parser = script_parser(__doc__)
    parser.add_argument("--scenario", choices=DATA_SCENARIOS, default="baxter")
    parser.add_argument(
        "--frames", type=positive_int, required=True, help="frames to generate at least"
    )
    parser.add_argument("--out", type=output_folder, required=True, help="the data set folder")
    parser.add_argument("--seed", type=nonnegative_int, default=0)
    parser.add_argument(
        "--workers",
        type=positive_int,
        default=1,
        help="sequences generated at once: 1 in this process, more as Ray workers",
    )
    parser.add_argument("--ray-address", type=ray_address, help=RAY_ADDRESS_HELP)
    parser.add_argument(
        "--sequence-frames",
        type=positive_int,
        help="frames per motion sequence (default 150 for the Baxter, 20 = 1 s for boxes)",
    )
    parser.add_argument(
        "--fps",
        type=positive_float,
        help="camera frame rate (default 30; boxes 20)",
    )
    parser.add_argument(
        "--k",
        type=positive_int,
        help="frames between the two of a pair (default 2 = 66 ms at 30 fps; boxes 3 = "
        "the thesis's 0.15 s at 20 fps)",
    )
    parser.add_argument(
        "--dynamics",
        choices=["kinematic", "physics"],
        default="kinematic",
        help="Baxter: follow commands exactly, or the PD-driven station",
    )
    parser.add_argument(
        "--motion",
        choices=["thesis", "babbling"],
        default="thesis",
        help="Baxter: IK targets + single-joint perturbations, or babbling",
    )
    parser.add_argument(
        "--joint-range",
        type=positive_float,
        default=None,
        help="Baxter: rad each joint stays within of the scenario's initial position (a "
        "workspace in front of the camera; default: the joint limits less 0.5 rad)",
    )
    parser.add_argument(
        "--in-view",
        action="store_true",
        help="Baxter: start sequences and whole-arm motions only where the camera sees the "
        "wrist and hand whole",
    )
    parser.add_argument(
        "--joint-weights",
        type=nonnegative_float,
        nargs=7,
        metavar="W",
        help="Baxter: relative weights of s0 s1 e0 e1 w0 w1 w2 as the joint a single-joint "
        "segment moves (default: all alike)",
    )
    parser.add_argument(
        "--camera-turn",
        type=nonnegative_float,
        default=DatasetConfig.camera_turn_deg,
        help="Baxter, deg: and turn it by up to this in each of roll, pitch and yaw",
    )
    fields = add_config_arguments(
        parser,
        DatasetConfig,
        {
            "visual_variant": list(VISUAL_VARIANTS),
            "clutter": nonnegative_int,
            "camera_shift": nonnegative_float,
            "camera_fraction": fraction,
            "upright_fraction": fraction,
            "upright_forces": ["lqr", "random"],
            "upright_spread": nonnegative_float,
            "push_force": positive_float,
        },
        defaults=DatasetConfig(),
    )
    parser.add_argument(
        "--stats-pairs",
        type=positive_int,
        default=200,
        help="pairs sampled for the motion statistics printed at the end",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    args.config_changes = config_changes(args, fields)
    low, high = args.config_changes.get("push_force", DatasetConfig.push_force)
    if low > high:
        parser.error(f"--push-force: LOW must not exceed HIGH, not {(low, high)}")
    if args.ray_address and args.workers == 1:
        parser.error("--ray-address: runs Ray workers, so it needs --workers 2 or more")
    return args


def motion_statistics(directory: Path, pairs: int, seed: int = 0) -> dict:
    """Mean flow of moving points (> 1 mm) and fraction of moving pixels over sampled pairs."""
    from learned_systems.flow.datasets import FlowPairs

    data = FlowPairs(directory, "all")
    rng = np.random.default_rng(seed)
    picks = rng.choice(len(data), size=min(pairs, len(data)), replace=False)
    magnitudes, moving_fraction, labelled = [], [], []
    for i in picks:
        item = data[int(i)]
        m = item["true_flow"].norm(dim=0).numpy()
        moving = m > 1e-3
        magnitudes.append(m[moving])
        moving_fraction.append(moving.mean())
        labelled.append((item["labels"].numpy() > 0).mean())
    flows = np.concatenate(magnitudes) if magnitudes else np.zeros(0)
    return {
        "pairs_sampled": int(len(picks)),
        "mean_moving_flow_cm": float(100 * flows.mean()) if len(flows) else 0.0,
        "moving_pixel_fraction": float(np.mean(moving_fraction)),
        "labelled_pixel_fraction": float(np.mean(labelled)),
    }


def main(argv=None) -> int:
    args = parse_args(argv)
    boxes = args.scenario.startswith("boxes")
    default_frames = {"baxter": 150, "cartpole": 10}.get(args.scenario, 20)
    config = DatasetConfig(
        scenario=args.scenario,
        frames_per_sequence=args.sequence_frames or default_frames,
        fps=50.0 if args.scenario == "cartpole" else args.fps or (20.0 if boxes else 30.0),
        k=args.k or (3 if boxes else 2),
        dynamics=args.dynamics,
        seed=args.seed,
        motion=ArmMotionConfig(
            kind=args.motion,
            joint_range=args.joint_range,
            in_view=args.in_view,
            joint_weights=None if args.joint_weights is None else tuple(args.joint_weights),
        ),
        camera_turn_deg=args.camera_turn,
        **args.config_changes,
    )
    try:
        config.validate()
    except DatasetError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    start = time.perf_counter()
    try:
        if args.workers > 1:  # an unreachable cluster fails before anything is written
            connect(args.ray_address, args.workers)
        before = 0
        if (args.out / "meta.json").exists():
            before = read_meta(args.out).num_frames
        meta = generate_dataset(
            config, args.out, args.frames, args.workers, not args.quiet, args.ray_address
        )
    except (DatasetError, ClusterError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    wall = time.perf_counter() - start
    made = meta.num_frames - before
    simulated = made / config.fps
    splits = {
        s: sum(q.frames for q in meta.sequences if q.split == s) for s in ("train", "val", "test")
    }
    print(
        f"{args.out}: {meta.num_frames} frames, {meta.num_pairs} pairs (k = {meta.k}) in "
        f"{len(meta.sequences)} sequences; frames per split {splits}"
    )
    if made:
        print(
            f"generated {made} frames in {wall:.1f} s: {made / wall:.1f} frames/s, "
            f"{simulated / wall:.2f}x real time ({args.workers} workers)"
        )
    stats = motion_statistics(args.out, args.stats_pairs)
    print(json.dumps(stats))
    return 0


if __name__ == "__main__":
    sys.exit(main())
