#!/usr/bin/env python3
"""Evaluate a trained IVG agent: its policy runs as a LeafSystem in the Sawyer tabletop
diagram (learned_systems.ivg.system), greedy (the Gaussian's mean) or, with --sample,
sampling the Gaussian as the training episodes do (episode i's noise seeded seed + i).

Examples:
  python scripts/evaluate_policy.py --checkpoint runs/ivg_reach/checkpoints/last.pt \\
      --episodes 10 --out runs/ivg_reach/eval
  python scripts/evaluate_policy.py --checkpoint runs/ivg_reach/checkpoints/last.pt \\
      --episodes 10 --sample --out runs/ivg_reach/eval_sampled
  python scripts/evaluate_policy.py --checkpoint ... --episodes 1 --meshcat --realtime 1

Prints each episode's return and their mean. The run folder (--out DIR) holds
config.json, eval.csv, results.json (the returns, their mean and std), the MCAP log of
every episode (cameras, proprioception, actions, reward terms), video.png (both cameras
every 2 s of the first episode) and, for a pixel agent, predictions.png: the first
episode's frames against the model's open-loop predictions (H context frames
reconstructed from the encoder, then N imagined from the true actions); meshcat.html
with --meshcat.
"""

from __future__ import annotations

import argparse
import sys

from diagrams.cli import (
    existing_file,
    nonnegative_float,
    nonnegative_int,
    output_folder,
    positive_int,
    script_parser,
)
from diagrams.sim.meshcat_tools import recorded_meshcat, write_run_config
from learned_systems.common.checkpoints import load_agent
from learned_systems.common.devices import add_device_argument, resolve_device
from learned_systems.common.run_folder import finish_run
from learned_systems.ivg.system import evaluate_agent


def parse_args(argv=None) -> argparse.Namespace:
    p = script_parser(__doc__)
    p.add_argument("--checkpoint", type=existing_file, required=True)
    p.add_argument("--task", help="default: the task the agent was trained on")
    p.add_argument(
        "--task-id", type=nonnegative_int, default=0, help="reward channel of a multi-task agent"
    )
    p.add_argument("--episodes", type=positive_int, default=10)
    p.add_argument("--episode-steps", type=positive_int, default=200)
    p.add_argument("--seed", type=nonnegative_int, default=10_000, help="episode i uses seed + i")
    p.add_argument(
        "--sample",
        action="store_true",
        help="sample the policy's Gaussian (the training episodes' behaviour), not its mean",
    )
    p.add_argument("--no-video", action="store_true", help="no cameras for a state agent")
    p.add_argument("--meshcat", action="store_true", help="show the run live in Meshcat")
    p.add_argument("--realtime", type=nonnegative_float, default=0.0, help="target realtime rate")
    p.add_argument("--out", type=output_folder, metavar="DIR", help="run folder")
    add_device_argument(p)
    args = p.parse_args(argv)
    if args.episodes < 1 or args.episode_steps < 1:
        p.error("--episodes and --episode-steps must be at least 1")
    return args


def main(argv=None) -> int:
    args = parse_args(argv)
    try:
        model, checkpoint = load_agent(args.checkpoint)
    except ValueError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    task = args.task or checkpoint["task"]
    meshcat = recorded_meshcat(args.meshcat)
    if args.out is not None:
        write_run_config(
            args.out, args, task=task, agent=checkpoint["config"], counters=checkpoint["counters"]
        )
    summary = evaluate_agent(
        model,
        task,
        args.episodes,
        args.seed,
        args.out,
        args.task_id,
        video=not args.no_video,
        meshcat=meshcat,
        realtime=args.realtime,
        episode_steps=args.episode_steps,
        device=resolve_device(args.device),
        sample=args.sample,
    )
    for k, value in enumerate(summary["returns"]):
        print(f"episode {k} (seed {args.seed + k}): return {value:.2f}")
    print(
        f"{task}: return {summary['mean']:.2f} ± {summary['std']:.2f} over {args.episodes} episodes"
    )
    finish_run(args.out, summary, meshcat)
    return 0


if __name__ == "__main__":
    sys.exit(main())
