#!/usr/bin/env python3
"""What each of the IVG `cpu` configuration's reductions costs in learning (issue 9).

The `cpu` configuration differs from the thesis's sizes (`paper`) in three ways: 32 x 32
instead of 64 x 64 images, slimmer widths, and 2 decoded frames instead of all N + 1. This
script undoes each in turn (and all three together) and trains every variant's learner
on the same fixed data set for the same wall time, measuring on held-out episodes how
well its model predicts, open loop over the N imagined steps, the rewards (what the value
gradient differentiates), the proprioception and the camera images (compared at 32 x 32,
the 64 x 64 predictions average-pooled), against updates and against seconds.

The data: `--episodes` episodes of the task at `--image-size` (64: the paper's), acted in
turn by the scripted controller on the true state plus Gaussian noise of `--noise` and
by N(0, 1) actions (an untrained agent's policy), so that rewards vary and the
behaviour's log-probabilities are known, and `--held-out` more for the evaluation.
Variants at half the resolution see the images average-pooled by 2.

    python scripts/ivg_reductions.py --task Reach-R --seconds 240 --out runs/ivg_reductions

The run folder: config.json, metrics.csv (per evaluation: variant, updates, training
seconds, held-out errors, the last training losses), results.json and table.md (at the
common number of updates and at the end), curves.png, held_out.mcap (the held-out
episodes) and checkpoints/<variant>.pt (loadable by scripts/evaluate_policy.py).
"""

from __future__ import annotations

import argparse
import dataclasses as dc
import sys
import time
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from diagrams.cli import (
    nonnegative_float,
    nonnegative_int,
    output_folder,
    positive_float,
    positive_int,
    script_parser,
)
from diagrams.sim.meshcat_tools import write_run_config
from diagrams.tabletop.env import EpisodeRecorder
from diagrams.tabletop.policies import ScriptedPolicy
from diagrams.tabletop.tasks import TASKS, get_task
from learned_systems.common.devices import add_device_argument, resolve_device
from learned_systems.common.presets import preset
from learned_systems.common.run_folder import CsvLog, finish_run
from learned_systems.ivg.model import (
    PRESETS,
    IVGConfig,
    pool_images,
    prediction_errors,
)
from learned_systems.ivg.training import (
    Learner,
    ReplayBuffer,
    TrainSpec,
    make_env,
    run_episode,
    save_checkpoint,
)

WIDTHS = (
    "conv_width",
    "proprio_hidden",
    "encoder_hidden",
    "latent_size",
    "transition_hidden",
    "decoder_width",
    "decoder_hidden",
    "head_hidden",
    "policy_hidden",
)
"""The size fields in which `cpu` is slimmer than `paper`."""
ERRORS = ("reward", "proprio", "image", "image_imagined")
FIELDS = (
    "variant",
    "updates",
    "seconds",
    *ERRORS,
    "reference_reward",
    "reference_image_imagined",
    "train_model",
    "train_reward",
    "train_image",
)
"""Columns of metrics.csv: held-out errors (prediction_errors), the no-model references
(reference_errors) and the last training losses."""
MILESTONES = frozenset([0] + [25 * 2**k for k in range(12)])
"""Update counts at which every variant is evaluated (besides every --eval-every seconds),
so that variants of different speeds are compared after equal numbers of updates."""


def variants(full_size: int) -> dict[str, dict]:
    """Overrides of the `cpu` configuration, one per undone reduction; `cpu` itself sees
    images at half of `full_size` (the paper's 64 -> cpu's 32)."""
    paper_widths = {k: getattr(PRESETS["paper"], k) for k in WIDTHS}
    half = full_size // 2
    return {
        "cpu": {"image_size": half},
        f"cpu, {full_size}x{full_size} images": {"image_size": full_size},
        "cpu, all frames decoded": {"image_size": half, "decoded_frames": None},
        "cpu, paper widths": {"image_size": half, **paper_widths},
        "paper sizes (cpu lr, batch)": {
            "image_size": full_size,
            "decoded_frames": None,
            **paper_widths,
        },
    }


class NoisyBehaviour:
    """A tabletop policy (called with the environment, as diagrams.tabletop.policies's) plus
    Gaussian noise of std `noise`: a behaviour with known log-probabilities, in
    run_episode's acting interface."""

    def __init__(self, env, policy, noise: float, seed: int):
        self.env, self.policy, self.noise = env, policy, noise
        self.rng = np.random.default_rng(seed)

    def reset(self) -> None:
        if hasattr(self.policy, "reset"):
            self.policy.reset()

    def __call__(self, observation: dict, task: int = 0) -> tuple[np.ndarray, np.ndarray, float]:
        mean = self.policy(self.env)
        sample = mean + self.noise * self.rng.standard_normal(mean.shape)
        log_prob = float(
            np.sum(
                -0.5 * ((sample - mean) / self.noise) ** 2 - np.log(self.noise * np.sqrt(2 * np.pi))
            )
        )
        return np.clip(sample, -1.0, 1.0), sample, log_prob


def collect(args, out: Path) -> tuple[list[dict], list[dict]]:
    """(training episodes, held-out episodes) at args.image_size, alternating the noisy
    scripted controller and N(0, 1) actions (an untrained agent's policy); the held-out
    ones are logged."""
    env = make_env(
        args.task, preset(PRESETS, "cpu", image_size=args.image_size), args.episode_steps
    )
    behaviours = [
        NoisyBehaviour(env, ScriptedPolicy(env.task), args.noise, args.seed),
        NoisyBehaviour(env, lambda env: np.zeros(5), 1.0, args.seed + 1),
    ]
    recorder = EpisodeRecorder(out / "held_out.mcap", env)
    train, held_out = [], []
    total = args.episodes + args.held_out
    returns: list[list[float]] = [[], []]
    for k in tqdm(range(total), desc="collecting episodes", unit="episode"):
        logged = k >= args.episodes
        if logged:
            recorder.begin_episode()
        seed = args.seed * 100_000 + k
        result = run_episode(
            env, behaviours[k % 2], seed=seed, record=recorder.record if logged else None
        )
        (held_out if logged else train).append(result["data"])
        returns[k % 2].append(result["return"])
    recorder.close()
    for name, r in zip(("noisy scripted", "N(0, 1) actions"), returns, strict=True):
        print(f"{name} returns: {np.mean(r):.1f} +- {np.std(r):.1f} ({len(r)} episodes)")
    return train, held_out


def reference_errors(batch: dict, config: IVGConfig, image_size: int) -> dict:
    """The held-out errors without a model: `reward` predicting the batch's mean reward,
    `image_imagined` repeating the last observed frame (H) for the N imagined ones (a
    model below it predicts the motion), at image_size."""
    H, N = config.history, config.model_horizon
    rewards = batch["rewards"][:, H - 1 : H - 1 + N]
    images = pool_images(batch["observations"]["images"][:, H - 1 : H + N], image_size)
    return {
        "reward": float((rewards - rewards.mean((0, 1))).pow(2).sum(-1).mean()),
        "image_imagined": float((images[:, 1:] - images[:, :1]).pow(2).mean()),
    }


def at_size(episodes: list[dict], size: int) -> list[dict]:
    """The episodes with their uint8 images average-pooled to size x size."""

    def pooled(images: np.ndarray) -> np.ndarray:
        small = pool_images(torch.as_tensor(images, dtype=torch.float32), size)
        return small.round().to(torch.uint8).numpy()

    return [{**e, "images": pooled(e["images"])} for e in episodes]


def train_variant(label: str, config: IVGConfig, train, held_out, args, log: CsvLog) -> list[dict]:
    """Trains one learner for args.seconds (evaluation time not counted), evaluating every
    args.eval_every seconds, at the MILESTONES and at the end; or, with args.updates, for
    that many updates, evaluating at the MILESTONES and at the end alone (the same rows
    on any machine). Returns the evaluation rows."""
    torch.manual_seed(args.seed)
    learner = Learner(config, resolve_device(args.device))
    replay = ReplayBuffer(10**9, config.sequence_length, seed=args.seed)
    evaluation = ReplayBuffer(10**9, config.sequence_length, seed=args.seed + 1)
    for episode in at_size(train, config.image_size):
        replay.add(episode)
    for episode in at_size(held_out, config.image_size):
        evaluation.add(episode)
    held_out_batch = evaluation.sample(args.eval_sequences, learner.device)
    common = args.image_size // 2
    reference = reference_errors(held_out_batch, config, common)
    rows, losses, trained = [], {}, 0.0

    def evaluate() -> None:
        learner.model.eval()
        row = {"variant": label, "updates": learner.updates, "seconds": round(trained, 2)}
        row.update(prediction_errors(learner.model, held_out_batch, image_size=common))
        row.update({f"reference_{k}": v for k, v in reference.items()})
        row.update({f"train_{k}": v for k, v in losses.items()})
        learner.model.train()
        log.write(row)
        rows.append(row)

    evaluate()
    next_eval = args.eval_every
    by_updates = args.updates is not None

    def finished() -> bool:
        return learner.updates >= args.updates if by_updates else trained >= args.seconds

    total, unit = (args.updates, "update") if by_updates else (args.seconds, "s")
    with tqdm(total=total, desc=label, unit=unit) as bar:
        while not finished():
            start = time.perf_counter()
            out = learner.update(replay.sample(config.batch_size, learner.device))
            step = time.perf_counter() - start
            trained += step
            bar.update(1 if by_updates else min(step, args.seconds - bar.n))
            losses = {k: out[k] for k in ("model", "reward", "image") if k in out}
            timed = not by_updates and trained >= next_eval
            if learner.updates in MILESTONES or timed or finished():
                evaluate()
                if timed:
                    next_eval += args.eval_every
    spec = TrainSpec(task=args.task, config=config, device=args.device)
    name = label.replace(",", "").replace(" ", "_").replace("(", "").replace(")", "")
    save_checkpoint(
        args.out / "checkpoints" / f"{name}.pt",
        learner,
        spec,
        {"updates": learner.updates, "env_steps": 0, "episodes": 0, "seconds": trained},
    )
    return rows


def at_updates(rows: list[dict], updates: int) -> dict:
    """The evaluation row after `updates` updates (a milestone every variant reached)."""
    return next(r for r in rows if r["updates"] == updates)


def summarise(results: dict[str, list[dict]], out: Path, common_size: int) -> dict:
    least = min(rows[-1]["updates"] for rows in results.values())
    common = max((m for m in MILESTONES if m <= least), default=0)

    def errors(row: dict) -> dict:
        return {k: row[k] for k in ERRORS if k in row}

    summary = {
        label: {
            "updates": rows[-1]["updates"],
            "updates_per_s": rows[-1]["updates"] / rows[-1]["seconds"],
            "at_end": errors(rows[-1]),
            "at_common_updates": errors(at_updates(rows, common)),
            "common_updates": common,
            "before_training": errors(rows[0]),
        }
        for label, rows in results.items()
    }
    seconds = max(rows[-1]["seconds"] for rows in results.values())
    lines = [
        "| variant | updates/s | updates | reward err. (end) | image MSE x1e3, imagined (end) "
        f"| reward err. (after {common} updates) "
        f"| image MSE x1e3, imagined (after {common} updates) |",
        "|---|---|---|---|---|---|---|",
    ]
    for label, s in summary.items():
        end, same = s["at_end"], s["at_common_updates"]
        lines.append(
            f"| {label} | {s['updates_per_s']:.2f} | {s['updates']} | {end['reward']:.4f} "
            f"| {1e3 * end['image_imagined']:.2f} | {same['reward']:.4f} "
            f"| {1e3 * same['image_imagined']:.2f} |"
        )
    reference = next(iter(results.values()))[-1]
    lines.append(
        f"| no model (mean reward; last frame repeated) | | | {reference['reference_reward']:.4f} "
        f"| {1e3 * reference['reference_image_imagined']:.2f} | | |"
    )
    lines += [
        "",
        f"Held-out open-loop errors over the N imagined steps; each variant trained "
        f"{seconds:.0f} s ('end'); images compared at {common_size} x {common_size}.",
    ]
    (out / "table.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return summary


def plot(results: dict[str, list[dict]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(11, 7))
    for label, rows in results.items():
        updates = [r["updates"] for r in rows]
        seconds = [r["seconds"] for r in rows]
        for row_axes, key in zip(axes, ("reward", "image_imagined"), strict=True):
            values = [r[key] for r in rows]
            row_axes[0].plot(updates, values, marker=".", label=label)
            row_axes[1].plot(seconds, values, marker=".", label=label)
    reference = next(iter(results.values()))[-1]
    for row_axes, key, name in zip(
        axes,
        ("reward", "image_imagined"),
        ("reward squared error", "imagined-frame MSE"),
        strict=True,
    ):
        row_axes[0].set_ylabel(f"held-out {name}")
        for ax in row_axes:
            ax.axhline(reference[f"reference_{key}"], color="k", ls="--", lw=1, label="no model")
            ax.set_yscale("log")
            ax.set_xlim(left=0)
            ax.grid(alpha=0.3)
    axes[1][0].set_xlabel("learner updates")
    axes[1][1].set_xlabel("training seconds (2 cores)")
    axes[0][0].set_xscale("symlog", linthresh=10)
    axes[1][0].set_xscale("symlog", linthresh=10)
    axes[0][1].legend(fontsize=8)
    fig.suptitle("IVG model, open loop over N imagined steps, held-out episodes")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def parse_args(argv=None) -> argparse.Namespace:
    p = script_parser(__doc__, whole=True)
    p.add_argument("--task", default="Reach-R", choices=list(TASKS))
    p.add_argument("--episodes", type=positive_int, default=40, help="training episodes")
    p.add_argument(
        "--held-out", type=positive_int, default=6, help="held-out episodes (evaluation)"
    )
    p.add_argument("--episode-steps", type=positive_int, default=200)
    p.add_argument(
        "--image-size", type=positive_int, default=64, help="collected images (paper: 64)"
    )
    p.add_argument(
        "--noise", type=nonnegative_float, default=0.5, help="behaviour noise std on [-1, 1]"
    )
    p.add_argument(
        "--seconds", type=positive_float, default=240.0, help="training time per variant"
    )
    p.add_argument(
        "--updates",
        type=positive_int,
        help="train each variant for this many updates instead of --seconds",
    )
    p.add_argument(
        "--eval-every", type=positive_float, default=20.0, help="seconds between evaluations"
    )
    p.add_argument("--eval-sequences", type=positive_int, default=64)
    p.add_argument("--only", nargs="+", help="train only these variants (labels as listed)")
    p.add_argument("--threads", type=positive_int, default=2)
    p.add_argument("--seed", type=nonnegative_int, default=0)
    add_device_argument(p)
    p.add_argument("--out", type=output_folder, required=True)
    args = p.parse_args(argv)
    if args.image_size < 16 or args.image_size & (args.image_size - 1):
        p.error("--image-size: must be a power of two >= 16")
    if args.out.exists() and any(args.out.iterdir()):
        p.error(f"--out: {args.out} exists and is not empty")
    chosen = variants(args.image_size)
    if unknown := set(args.only or []) - set(chosen):
        p.error(f"--only: unknown variants {sorted(unknown)}; known: {list(chosen)}")
    return args


def main(argv=None) -> int:
    args = parse_args(argv)
    chosen = variants(args.image_size)
    if args.only:
        chosen = {k: v for k, v in chosen.items() if k in args.only}
    args.out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(args.threads)
    task = get_task(args.task)
    configs = {
        label: preset(PRESETS, "cpu", num_rewards=len(task.channels), **overrides)
        for label, overrides in chosen.items()
    }
    write_run_config(args.out, args, variants={label: dc.asdict(c) for label, c in configs.items()})
    train, held_out = collect(args, args.out)
    log = CsvLog(args.out / "metrics.csv", list(FIELDS))
    results = {
        label: train_variant(label, config, train, held_out, args, log)
        for label, config in configs.items()
    }
    summary = summarise(results, args.out, args.image_size // 2)
    plot(results, args.out / "curves.png")
    finish_run(args.out, summary)
    return 0


if __name__ == "__main__":
    sys.exit(main())
