#!/usr/bin/env python3
"""Run episodes of an IVG tabletop task (thesis 4.5) with a scripted or random policy and
print their returns.

Examples:
  python scripts/tabletop.py --task Lift-R --policy scripted --episodes 10
  python scripts/tabletop.py --task Stack-R --episodes 2 --meshcat --realtime 1 --out runs/stack
  python scripts/tabletop.py --all-tasks --episodes 3 --out runs/tabletop_all

The run folder (--out DIR) holds config.json (the resolved configuration), episodes.csv
(return, final reward channels, lift height and failure per episode), steps.csv (every
step's reward terms), results.json (each task's returns and every episode's summary; also
--json), rewards.png (reward per step), cameras.png (frames of the first episode), one
MCAP log per task (images, proprioception, actions, reward terms) and meshcat.html with
--meshcat.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses as dc
import json
import sys
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from diagrams.cli import (
    add_config_arguments,
    config_changes,
    nonnegative_float,
    nonnegative_int,
    output_folder,
    positive_int,
    script_parser,
    writable_file,
)
from diagrams.sim.meshcat_tools import recorded_meshcat, write_run_config
from diagrams.tabletop.env import EpisodeRecorder, TabletopEnv
from diagrams.tabletop.policies import POLICIES, make_policy
from diagrams.tabletop.scene import TabletopConfig
from diagrams.tabletop.tasks import TASKS
from learned_systems.common.run_folder import finish_run

SCENE_FIELDS = {"episode_steps": positive_int, "image_size": positive_int}
"""The TabletopConfig fields the command line sets."""


def parse_args(argv=None) -> argparse.Namespace:
    parser = script_parser(__doc__)
    parser.add_argument(
        "--task", nargs="+", default=["Lift-R"], help=f"one or more of: {', '.join(TASKS)}"
    )
    parser.add_argument("--all-tasks", action="store_true", help="every task in turn")
    parser.add_argument("--policy", choices=POLICIES, default="scripted")
    parser.add_argument("--episodes", type=positive_int, default=3)
    parser.add_argument("--seed", type=nonnegative_int, default=0, help="episode i uses seed + i")
    scene_fields = add_config_arguments(parser, TabletopConfig, SCENE_FIELDS, TabletopConfig())
    parser.add_argument("--no-cameras", action="store_true", help="skip rendering (faster)")
    parser.add_argument("--meshcat", action="store_true", help="show the run live in Meshcat")
    parser.add_argument(
        "--realtime", type=nonnegative_float, default=0.0, help="target realtime rate"
    )
    parser.add_argument("--out", type=output_folder, metavar="DIR", help="run folder")
    parser.add_argument("--json", type=writable_file, help="write results.json's content here too")
    args = parser.parse_args(argv)
    args.scene_changes = config_changes(args, scene_fields)
    if args.all_tasks:
        args.task = list(TASKS)
    unknown = [t for t in args.task if t not in TASKS]
    if unknown:
        parser.error(f"unknown task(s) {unknown}; known tasks: {', '.join(TASKS)}")
    return args


def run_episode(env, policy, seed, recorder=None, realtime=0.0, frames=None) -> dict:
    """One episode; returns its summary and appends each step's terms to `steps`."""
    observation = env.reset(seed=seed)
    policy.reset()
    if recorder is not None:
        recorder.begin_episode()
        recorder.record(observation, None, None)
    if frames is not None and "images" in observation:
        frames.append(observation["images"])
    total = np.zeros(len(env.task.channels))
    steps, failure, start = [], None, time.perf_counter()
    while True:
        action = policy(env)
        result = env.step(action)
        total += result.rewards
        steps.append(
            {
                "step": env.steps,
                **{
                    f"reward_{c}": float(r)
                    for c, r in zip(env.task.channels, result.rewards, strict=True)
                },
                **result.terms,
            }
        )
        if recorder is not None:
            recorder.record(result.observation, action, result)
        if frames is not None and "images" in result.observation and env.steps % 40 == 0:
            frames.append(result.observation["images"])
        if realtime > 0:
            lag = env.context.get_time() / realtime - (time.perf_counter() - start)
            if lag > 0:
                time.sleep(lag)
        if result.terminated or result.truncated:
            failure = result.failure
            break
    state = env.scene_state()
    return {
        "task": env.task.name,
        "seed": seed,
        "steps": env.steps,
        "return": float(total[0]),
        "returns": [float(x) for x in total],
        "final_reward": float(result.rewards[0]),
        "lift_height": {name: round(state.lift_height(name), 4) for name in state.positions},
        "grasp_at_end": bool(state.grasp),
        "failure": failure,
        "wall_s": time.perf_counter() - start,
        "step_terms": steps,
    }


def plot_rewards(episodes: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = sorted({e["task"] for e in episodes}, key=list(TASKS).index)
    fig, axes = plt.subplots(len(tasks), 1, figsize=(7, 2.2 * len(tasks)), squeeze=False)
    for ax, task in zip(axes[:, 0], tasks, strict=True):
        for e in (e for e in episodes if e["task"] == task):
            key = next(k for k in e["step_terms"][0] if k.startswith("reward_"))
            ax.plot([s[key] for s in e["step_terms"]], lw=1, label=f"seed {e['seed']}")
        ax.set_title(f"{task}: reward per step", fontsize=9)
        ax.set_ylabel("reward")
        ax.legend(fontsize=7, ncol=5)
    axes[-1, 0].set_xlabel("control step (50 ms)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def save_frames(frames: list[np.ndarray], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [
        np.concatenate([np.moveaxis(f[:3], 0, -1), np.moveaxis(f[3:], 0, -1)], axis=1)
        for f in frames
    ]
    plt.imsave(path, np.concatenate(rows, axis=0))


def main(argv=None) -> int:
    args = parse_args(argv)
    config = TabletopConfig(**args.scene_changes)
    meshcat = recorded_meshcat(args.meshcat)
    if args.out is not None:
        write_run_config(args.out, args, tabletop_config=dc.asdict(config))
    episodes, frames = [], []
    bar = tqdm(total=len(args.task) * args.episodes, desc="episodes", unit="ep")
    for task in args.task:
        env = TabletopEnv(task, config, cameras=not args.no_cameras, meshcat=meshcat)
        policy = make_policy(args.policy, env.task, args.seed)
        recorder = None if args.out is None else EpisodeRecorder(args.out / f"{task}.mcap", env)
        try:
            for i in range(args.episodes):
                keep = frames if (not frames and i == 0 and task == args.task[0]) else None
                episodes.append(
                    run_episode(env, policy, args.seed + i, recorder, args.realtime, keep)
                )
                e = episodes[-1]
                bar.set_postfix_str(f"{task} return {e['return']:.1f}")
                bar.update(1)
        finally:
            if recorder is not None:
                recorder.close()
    bar.close()
    print(f"{'task':<22} {'episodes':>8} {'return (mean ± std)':>22} {'final reward':>13} failures")
    tasks = {}
    for task in args.task:
        mine = [e for e in episodes if e["task"] == task]
        returns = np.array([e["return"] for e in mine])
        finals = np.array([e["final_reward"] for e in mine])
        failures = sum(e["failure"] is not None for e in mine)
        tasks[task] = {
            "episodes": len(mine),
            "return_mean": float(returns.mean()),
            "return_std": float(returns.std()),
            "final_reward_mean": float(finals.mean()),
            "failures": failures,
        }
        print(
            f"{task:<22} {len(mine):>8} {returns.mean():>14.1f} ± {returns.std():<6.1f} "
            f"{finals.mean():>13.2f} {failures}"
        )
    summaries = [{k: v for k, v in e.items() if k != "step_terms"} for e in episodes]
    if args.out is not None:
        with open(args.out / "episodes.csv", "w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(
                [
                    "task",
                    "seed",
                    "steps",
                    "return",
                    "final_reward",
                    "lift_height",
                    "failure",
                    "wall_s",
                ]
            )
            for e in summaries:
                writer.writerow(
                    [
                        e["task"],
                        e["seed"],
                        e["steps"],
                        e["return"],
                        e["final_reward"],
                        json.dumps(e["lift_height"]),
                        e["failure"] or "",
                        round(e["wall_s"], 2),
                    ]
                )
        with open(args.out / "steps.csv", "w", newline="") as f:
            keys = sorted({k for e in episodes for s in e["step_terms"] for k in s})
            writer = csv.DictWriter(f, ["task", "seed", *keys])
            writer.writeheader()
            for e in episodes:
                for s in e["step_terms"]:
                    writer.writerow({"task": e["task"], "seed": e["seed"], **s})
        plot_rewards(episodes, args.out / "rewards.png")
        if frames:
            save_frames(frames, args.out / "cameras.png")
    finish_run(args.out, {"tasks": tasks, "episodes": summaries}, meshcat, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
