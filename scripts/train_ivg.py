#!/usr/bin/env python3
"""Train an Imagined Value Gradients agent (thesis ch. 4), or its baselines SVG(0) and MPO,
on a tabletop task.

Examples:
  python scripts/train_ivg.py --task Reach-R --config cpu --observations state \\
      --actors 1 --env-steps 60000 --out runs/ivg_reach
  python scripts/train_ivg.py --task Reach-R --config cpu --observations state \\
      --agent svg0 --out runs/svg0_reach                 # SVG(0)
  python scripts/train_ivg.py --task Lift-R --observations state --agent mpo \\
      --out runs/mpo_state_lift                          # MPO-State
  python scripts/train_ivg.py --task Stack-R --config paper --actors 8 --device cuda \\
      --out runs/ivg_stack                               # the thesis's set-up, for a GPU
  python scripts/train_ivg.py --task Lift-R --transfer runs/ivg_stack/checkpoints/last.pt \\
      --out runs/ivg_lift_transfer                       # thesis 4.5.7
  python scripts/train_ivg.py --task Lift-R --observations state --actors 32 \\
      --ray-address auto --out runs/ivg_lift_cluster     # on a running Ray cluster

The run folder (see learned_systems.ivg.training) holds config.json, episodes.csv,
metrics.csv, checkpoints/last.pt, learning_curves.png and eval/ (greedy episodes of the
final policy) and, with --eval-every N, evaluations.csv, checkpoints/best.pt and
eval_best/ (greedy evaluations every N environment steps, the best one's policy kept and
evaluated at the end); --resume continues a run from its checkpoint and saved replay
(exactly, with --actors 0).
Evaluate again with scripts/evaluate_policy.py.
"""

from __future__ import annotations

import argparse
import sys

import torch

from diagrams.cli import (
    add_config_arguments,
    config_changes,
    nonnegative_float,
    nonnegative_int,
    output_folder,
    positive_float,
    positive_int,
    ray_address,
    script_parser,
)
from diagrams.cluster import ClusterError, connect
from diagrams.tabletop.env import FEATURES_PER_OBJECT
from diagrams.tabletop.tasks import TASKS, get_task
from learned_systems.common.checkpoints import read_agent_checkpoint
from learned_systems.common.devices import device_argument
from learned_systems.common.presets import preset
from learned_systems.common.run_folder import finish_run, run_folder_problem
from learned_systems.ivg.model import PRESETS, IVGConfig
from learned_systems.ivg.training import TrainSpec, train

AGENTS = {
    "ivg": {},
    "svg0": {"policy_horizon": 0, "kl_weight": 1e-3, "learning_rate": 1e-4},
    "mpo": {"agent": "mpo", "learning_rate": 1e-4, "policy_hidden": 200, "critic_hidden": 300},
}
"""Each --agent's changes to the --config preset: the thesis's (4.5.6) for SVG(0), λ 1e-3
and lr 1e-4, and for MPO; --learning-rate and --kl-weight override them."""

CONFIG_FIELDS = {
    "policy_horizon": nonnegative_int,
    "learning_rate": positive_float,
    "kl_weight": nonnegative_float,
}
"""The IVGConfig fields the command line sets over the preset and the --agent's changes."""

SPEC_FIELDS = {
    "actors": nonnegative_int,
    "env_steps": positive_int,
    "hours": positive_float,
    "warmup": nonnegative_int,
    "update_ratio": nonnegative_float,
    "replay_capacity": positive_int,
    "episode_steps": positive_int,
    "checkpoint_period": positive_float,
    "metrics_period": positive_int,
    "eval_episodes": nonnegative_int,
    "eval_every": nonnegative_int,
    "seed": nonnegative_int,
    "device": device_argument,
    "ray_address": ray_address,
}
"""The TrainSpec fields the command line sets (a flag each, its help the field's doc)."""


def parse_args(argv=None) -> argparse.Namespace:
    p = script_parser(__doc__, whole=True)
    p.add_argument("--task", default="Reach-R", choices=list(TASKS))
    p.add_argument("--config", default="cpu", choices=list(PRESETS))
    p.add_argument(
        "--observations",
        default="pixels",
        choices=["pixels", "state"],
        help="images + proprioception, or object features + proprioception",
    )
    p.add_argument(
        "--agent",
        default="ivg",
        choices=list(AGENTS),
        help="ivg: IVG(N) (N = --policy-horizon); svg0: SVG(0), IVG's model with a learned Q "
        "in place of the imagined values, at the thesis's λ 1e-3 and lr 1e-4; mpo: the MPO "
        "baseline (model-free; with --observations state, MPO-State), at the thesis's lr 1e-4, "
        "policy 3 x 200 and Q 3 x 300",
    )
    add_config_arguments(p, IVGConfig, CONFIG_FIELDS)
    add_config_arguments(p, TrainSpec, SPEC_FIELDS, TrainSpec())
    p.add_argument("--out", type=output_folder, required=True, help="run folder")
    p.add_argument("--resume", action="store_true", help="continue the run in --out")
    p.add_argument("--transfer", help="start from this checkpoint's encoder/transition/decoder")
    args = p.parse_args(argv)
    if args.ray_address and args.actors == 0:
        p.error("--ray-address: runs Ray actors, so it needs --actors 1 or more")
    if args.eval_every and not args.eval_episodes:
        p.error("--eval-every: each evaluation runs --eval-episodes episodes: give 1 or more")
    if args.agent != "ivg" and args.policy_horizon is not None:
        p.error(f"--policy-horizon: only for --agent ivg, not {args.agent}")
    if problem := run_folder_problem(args.out, args.resume):
        p.error(problem)
    return args


def main(argv=None) -> int:
    args = parse_args(argv)
    torch.set_num_threads(1)
    task = get_task(args.task)
    overrides = {
        "pixels": args.observations == "pixels",
        "feature_size": FEATURES_PER_OBJECT * len(task.objects),
        "num_rewards": len(task.channels),
    }
    overrides.update(AGENTS[args.agent])
    overrides.update(config_changes(args, list(CONFIG_FIELDS)))
    if args.transfer:
        read_agent_checkpoint(args.transfer)  # a bad file fails before any process starts
    spec = TrainSpec(
        task=args.task,
        config=preset(PRESETS, args.config, **overrides),
        **config_changes(args, list(SPEC_FIELDS)),
    )
    try:
        if spec.actors:  # an unreachable cluster fails before the run folder is made
            connect(spec.ray_address, spec.actors)
        run = train(spec, args.out, resume=args.resume, transfer=args.transfer)
    except (ValueError, ClusterError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    finish_run(run)
    return 0


if __name__ == "__main__":
    sys.exit(main())
