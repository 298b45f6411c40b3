#!/usr/bin/env python3
"""Write a checkpoint without its optimizer state: what `models/checkpoints/` ships.

A flow model's checkpoint (SE3-Net, SE3-Pose-Net, flow baseline) can also be rebuilt to
take clouds at `--input-fold` times its training resolution, or with another
`--mask-stride`: the start of a fine-tune (`checkpoints.export_flow_model`). A cart-pole
Dynamics-Net's checkpoint is written as `checkpoints.save_dynamics_net` writes it.

Examples:
  python scripts/export_checkpoint.py runs/se3posenet/checkpoints/best.pt \\
      models/checkpoints/se3posenet_cpu.pt
  python scripts/export_checkpoint.py models/checkpoints/se3posenet_120x160_cpu.pt \\
      runs/ft_fold2/checkpoints/last.pt --input-fold 2
"""

from __future__ import annotations

import sys
from pathlib import Path

import torch

from diagrams.cli import positive_int, script_parser
from learned_systems.common.checkpoints import (
    DYNAMICS_NET,
    CheckpointError,
    export_flow_model,
    load_dynamics_net,
    save_dynamics_net,
)


def main(argv=None) -> int:
    parser = script_parser(__doc__)
    parser.add_argument("source", type=Path, help="a run's checkpoint (last.pt or best.pt)")
    parser.add_argument("target", type=Path, help="the file to write")
    parser.add_argument("--input-fold", type=positive_int, help="flow models: fold F x F blocks")
    parser.add_argument("--mask-stride", type=positive_int, help="flow models: masks at 1/S")
    args = parser.parse_args(argv)
    if not args.source.is_file():
        parser.error(f"source: no such file {args.source}")
    if args.target.resolve() == args.source.resolve():
        parser.error("target: the same file as the source")
    if args.target.is_dir():
        parser.error(f"target: {args.target} is a folder")
    try:
        payload = torch.load(args.source, map_location="cpu", weights_only=False)
    except Exception as error:  # torch raises many kinds for a bad file
        print(f"error: cannot read {args.source}: {error}", file=sys.stderr)
        return 2
    try:
        if isinstance(payload, dict) and payload.get("format") == DYNAMICS_NET:
            if args.input_fold or args.mask_stride:
                parser.error("--input-fold and --mask-stride apply to flow models")
            args.target.parent.mkdir(parents=True, exist_ok=True)
            save_dynamics_net(args.target, load_dynamics_net(args.source), payload["iteration"])
        else:
            args.target.parent.mkdir(parents=True, exist_ok=True)
            export_flow_model(args.source, args.target, args.mask_stride, args.input_fold)
    except (CheckpointError, ValueError, OSError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    print(f"wrote {args.target}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
