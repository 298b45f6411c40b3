#!/usr/bin/env python3
"""Servo the Baxter's right arm to a goal seen only as a depth image (thesis 3.4-3.5.6):
one task from explicit joint configurations, or the thesis's benchmark of 11 tasks, for
one or more controllers and perturbations.

Examples:
  python scripts/servo.py --start-q 0.3,-0.2,0.4,1.0,-0.4,1.0,0 --goal-q 0,-0.5,0,1.2,0,0.8,0 \\
      --meshcat --realtime 1 --out runs/servo_one
  python scripts/servo.py --tasks 11 --seed 0 --controller gn bp obs \\
      --se3net-checkpoint runs/se3net/checkpoints/last.pt \\
      --perturbation none camera_moved occlusion distractor depth_noise --out runs/servo_bench

The run folder (--out DIR) holds config.json, results.json, metrics.csv (joint errors of
every step), table.md, convergence.png and one MCAP log per condition.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses as dc
import sys
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm
from tqdm.contrib.logging import logging_redirect_tqdm

from diagrams.cli import (
    add_config_arguments,
    existing_file,
    finite_vector,
    nonnegative_float,
    nonnegative_int,
    output_folder,
    positive_float,
    positive_int,
    script_parser,
    with_negative_values,
    writable_file,
)
from diagrams.sim.meshcat_tools import recorded_meshcat, write_run_config
from learned_systems.common.checkpoints import CheckpointError, load_flow_model
from learned_systems.common.devices import add_device_argument, resolve_device
from learned_systems.common.run_folder import finish_run
from learned_systems.visuomotor.diagnostics import encoder_bound, pose_sensitivity
from learned_systems.visuomotor.loop import (
    CONTROLLERS,
    SHIPPED_CHECKPOINT,
    SHIPPED_POSE_SPACE_CHECKPOINT,
    ServoLoop,
)
from learned_systems.visuomotor.servo import SPACES, SPEED_RULES, ServoConfig
from learned_systems.visuomotor.tasks import (
    PERTURBATIONS,
    SUCCESS_DEG,
    ServoTask,
    arm_in_view_test,
    baxter_arm_limits,
    benchmark_tasks,
    data_joint_box,
    prediction_horizon,
)

THESIS = {
    # thesis 3.5.6 (simulation) and Table 3.2 (real robot): final joint error (deg), failures
    ("gn", "none"): "≈0 / 0 (sim.)",
    ("bp", "none"): "≈0 / 0 (sim.)",
    ("gn", "camera_moved"): "1.4 / 1 (real)",
    ("gn", "camera_forward"): "1.4 / 1 (real, 3 poses)",
    ("gn", "camera_left"): "1.4 / 1 (real, 3 poses)",
    ("gn", "camera_right"): "1.4 / 1 (real, 3 poses)",
    ("gn", "occlusion"): "1.9 / 1 (real)",
    ("gn", "distractor"): "2.5 / 2 (real)",
}
LABELS = {
    "gn": "SE3-Pose-Nets, Gauss-Newton",
    "bp": "SE3-Pose-Nets, backprop",
    "obs": "SE3-Nets, Algorithm 1 (true association)",
    "oracle": "true poses and kinematics (oracle)",
}


JOINT_NAMES = ["s0", "s1", "e0", "e1", "w0", "w1", "w2"]


JOINT_VECTORS = ("--start-q", "--goal-q")


def parse_args(argv=None) -> argparse.Namespace:
    parser = script_parser(__doc__)
    parser.add_argument(
        "--checkpoint",
        type=existing_file,
        help="SE3-Pose-Net (gn, bp); default: the shipped model of the --space, "
        "models/checkpoints/se3posenet_posespace_cpu.pt (poses) or se3posenet_cpu.pt (centroids)",
    )
    parser.add_argument(
        "--se3net-checkpoint", type=existing_file, help="SE3-Net for --controller obs"
    )
    joint_vector = finite_vector(7)
    parser.add_argument("--start-q", type=joint_vector, help="7 right-arm joint angles, rad")
    parser.add_argument("--goal-q", type=joint_vector, help="7 right-arm joint angles, rad")
    parser.add_argument(
        "--tasks", type=positive_int, help="run the benchmark: N tasks (thesis: 11)"
    )
    parser.add_argument("--seed", type=nonnegative_int, default=0, help="benchmark task seed")
    parser.add_argument(
        "--error-deg", type=positive_float, default=25.0, help="benchmark initial error"
    )
    parser.add_argument(
        "--in-view-tasks",
        action="store_true",
        help="draw only benchmark tasks whose start and goal show the lower forearm and hand "
        "whole in the scenario's camera (another task set than the default's)",
    )
    parser.add_argument("--controller", nargs="+", choices=CONTROLLERS, default=["gn"])
    parser.add_argument(
        "--perturbation", nargs="+", choices=sorted(PERTURBATIONS), default=["none"]
    )
    parser.add_argument("--steps", type=positive_int, default=200, help="control steps per task")
    add_config_arguments(
        parser,
        ServoConfig,
        {
            "max_speed": positive_float,
            "space": list(SPACES),
            "speed": list(SPEED_RULES),
            "decay_fraction": positive_float,
            "controlled_joints": nonnegative_int,
        },
        defaults=ServoConfig(),
    )
    parser.add_argument(
        "--oracle-method",
        choices=("gn", "bp"),
        default="gn",
        help="the oracle's direction: Gauss-Newton or backprop, on the true link poses",
    )
    add_device_argument(parser)
    parser.add_argument(
        "--threads",
        type=positive_int,
        default=1,
        help="torch CPU threads (1: the small networks gain nothing from more, and a second "
        "thread makes the loop 10x slower whenever another job shares the cores)",
    )
    parser.add_argument("--out", type=output_folder, metavar="DIR", help="run folder")
    parser.add_argument("--json", type=writable_file, help="write the results here too")
    parser.add_argument(
        "--log-image-period",
        type=positive_float,
        help="s between logged images and clouds (default: every frame for one task, 1 s "
        "for the benchmark)",
    )
    parser.add_argument(
        "--sensitivity",
        action="store_true",
        help="first measure how the SE3-Pose-Net's poses follow each joint (0.1 rad at each "
        "task's goal; needs gn or bp): printed and kept in results.json",
    )
    parser.add_argument(
        "--encoder-bound",
        action="store_true",
        help="first servo each task kinematically on the encoder's own Jacobian of its "
        "poses (by rendering; what a perfect transition would reach in pose space, whatever "
        "--space says; needs gn or bp): printed, kept in results.json and plotted",
    )
    parser.add_argument(
        "--pipelined",
        action="store_true",
        help="run each learned controller's network beside the simulator, on each frame while "
        "the next is rendered, and act on it one control period late (the oracle, which has "
        "no network, runs as it is)",
    )
    parser.add_argument(
        "--render-full-size",
        action="store_true",
        help="render the camera at its own 320x240 and subsample the cloud to the network's "
        "input (default: render at the network's input size, the same rays)",
    )
    parser.add_argument("--meshcat", action="store_true", help="show the run live in Meshcat")
    parser.add_argument(
        "--realtime",
        type=nonnegative_float,
        default=0.0,
        help="target realtime rate (0: as fast as it runs)",
    )
    argv = sys.argv[1:] if argv is None else list(argv)
    args = parser.parse_args(with_negative_values(argv, JOINT_VECTORS))
    if args.checkpoint is None:
        args.checkpoint = (
            SHIPPED_POSE_SPACE_CHECKPOINT if args.space == "poses" else SHIPPED_CHECKPOINT
        )
    if args.tasks is None and (args.start_q is None or args.goal_q is None):
        parser.error("give --start-q and --goal-q, or --tasks N")
    if args.controlled_joints > 7:
        parser.error(f"--controlled-joints: the arm has 7 joints, not {args.controlled_joints}")
    if args.tasks is None:
        lower, upper = baxter_arm_limits()
        for flag, q in zip(JOINT_VECTORS, (args.start_q, args.goal_q), strict=True):
            outside = [
                f"{JOINT_NAMES[j]} {q[j]:.3f} not in [{lower[j]:.3f}, {upper[j]:.3f}]"
                for j in range(7)
                if not lower[j] <= q[j] <= upper[j]
            ]
            if outside:
                parser.error(f"{flag}: outside the joint limits (rad): {'; '.join(outside)}")
    if "obs" in args.controller and args.se3net_checkpoint is None:
        parser.error("--controller obs needs --se3net-checkpoint")
    backprop = "bp" in args.controller or (
        "oracle" in args.controller and args.oracle_method == "bp"
    )
    if args.speed == "step" and backprop:
        parser.error(
            "--speed step needs Gauss-Newton controllers (a backprop gradient has no length)"
        )
    diagnostics = {"--sensitivity": args.sensitivity, "--encoder-bound": args.encoder_bound}
    for flag, given in diagnostics.items():
        if given and not {"gn", "bp"} & set(args.controller):
            parser.error(f"{flag} needs --controller gn or bp (a pose-space model)")
    return args


def mean_std(values) -> str:
    values = np.asarray(values, float)
    return f"{values.mean():.2f} ± {values.std():.2f}"


def controller_label(
    controller: str, space: str, speed: str, pipelined: bool = False, oracle_method: str = "gn"
) -> str:
    """The table's name of a controller, with the space (gn, bp), the oracle's method, the
    speed rule and the pipelining when they are not the thesis's."""
    notes = [space] if controller in ("gn", "bp") and space != "poses" else []
    notes += ["backprop"] if controller == "oracle" and oracle_method == "bp" else []
    notes += [f"speed {speed}"] if controller != "bp" and speed != "decay" else []
    notes += ["pipelined"] if pipelined and controller != "oracle" else []
    return LABELS[controller] + (f" ({', '.join(notes)})" if notes else "")


def table(
    results: dict,
    space: str = "poses",
    speed: str = "decay",
    pipelined: bool = False,
    oracle_method: str = "gn",
) -> str:
    lines = [
        "| controller | perturbation | final joint error (deg, mean ± sd) | max joint error "
        f"(deg) | success (all < {SUCCESS_DEG}°) | diverged | error of the tasks not diverged "
        "(deg, the thesis's measure) | loop (Hz) | perception + control (ms/step) | thesis "
        "(error / failures) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for (controller, perturbation), runs in results.items():
        final = [r["mean_final_error_deg"] for r in runs]
        worst = [max(r["final_error_deg"]) for r in runs]
        kept = [f for f, r in zip(final, runs, strict=True) if not r["diverged"]]
        label = controller_label(controller, space, speed, pipelined, oracle_method)
        lines.append(
            f"| {label} | {perturbation} | {mean_std(final)} | {max(worst):.2f} | "
            f"{sum(r['success'] for r in runs)}/{len(runs)} | "
            f"{len(runs) - len(kept)} | {f'{np.mean(kept):.2f}' if kept else '–'} | "
            f"{np.mean([r['loop_hz'] for r in runs]):.1f} | "
            f"{compute_ms(runs)} | "
            f"{THESIS.get((controller, perturbation), '')} |"
        )
    return "\n".join(lines)


def compute_ms(runs: list[dict]) -> str:
    """The mean perception + control ms per step, with the data association's share
    (Algorithm 1's) when there is one."""
    text = f"{np.mean([r['controller_ms'] for r in runs]):.1f}"
    association = np.mean([r["association_ms"] for r in runs])
    return text + (f" (association {association:.1f})" if association > 0 else "")


def sensitivity_table(medians: dict, step: float) -> str:
    rows = {
        "encoded": f"‖Δp‖ of the encoder per {step} rad",
        "cosine": "cosine, transition vs encoder",
        "ratio": "‖predicted‖ / ‖encoded‖",
    }
    lines = [
        "| median over the goals | " + " | ".join(JOINT_NAMES) + " |",
        "|---" * (len(JOINT_NAMES) + 1) + "|",
    ]
    for key, label in rows.items():
        lines.append(f"| {label} | " + " | ".join(f"{v:.4f}" for v in medians[key]) + " |")
    return "\n".join(lines)


def bound_summary(errors_deg: list[np.ndarray]) -> dict:
    """The encoder bound's final errors (deg) per task, per joint on average, successes."""
    final = np.array([np.abs(e[-1]) for e in errors_deg])
    return {
        "final_error_deg": final.tolist(),
        "mean_final_error_deg": float(final.mean()),
        "per_joint_mean_deg": final.mean(axis=0).tolist(),
        "successes": int((final.max(axis=1) < SUCCESS_DEG).sum()),
        "tasks": len(final),
    }


def bound_line(bound: dict) -> str:
    return (
        f"encoder bound (a perfect transition): final error {bound['mean_final_error_deg']:.2f}°"
        f" on average, per joint {' '.join(f'{e:.1f}' for e in bound['per_joint_mean_deg'])}°,"
        f" {bound['successes']}/{bound['tasks']} within {SUCCESS_DEG}°"
    )


def plot(curves: dict, path: Path) -> None:
    """convergence.png: per condition, each joint's |error| averaged over the tasks (top)
    and each task's largest joint error (bottom), against control steps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(curves)
    fig, axes = plt.subplots(2, n, figsize=(4.2 * n, 6.4), squeeze=False, sharex=True)
    for column, ((controller, perturbation), errors) in enumerate(curves.items()):
        errors = np.abs(np.array(errors))  # (tasks, steps + 1, 7)
        top, bottom = axes[0, column], axes[1, column]
        for joint in range(errors.shape[2]):
            top.semilogy(errors[:, :, joint].mean(axis=0) + 1e-3, lw=1, label=JOINT_NAMES[joint])
        for task in errors:
            bottom.semilogy(task.max(axis=1) + 1e-3, lw=1)
        for ax in (top, bottom):
            ax.axhline(SUCCESS_DEG, color="k", ls="--", lw=0.8)
        top.set(title=f"{controller}, {perturbation}", ylabel="mean |joint error| (deg)")
        bottom.set(xlabel="control step (1/30 s)", ylabel="largest joint error (deg)")
    axes[0, 0].legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv=None) -> int:
    args = parse_args(argv)
    torch.set_num_threads(args.threads)
    with logging_redirect_tqdm():  # warnings go above the progress bars, not through them
        return run(args)


def run(args: argparse.Namespace) -> int:
    """Runs the task or benchmark that `args` asks for and writes its results."""
    trained = None
    if args.tasks is not None or args.sensitivity or args.encoder_bound:
        try:
            _, trained = load_flow_model(args.checkpoint)
        except CheckpointError as error:
            print(f"error: {error}", file=sys.stderr)
            return 2
    if args.tasks is not None:
        try:  # the goals lie where the SE3-Pose-Net's training data went
            box = data_joint_box(trained.get("data_generator"))
            accept = arm_in_view_test() if args.in_view_tasks else None
            tasks = benchmark_tasks(args.tasks, args.seed, args.error_deg, box=box, accept=accept)
        except (CheckpointError, ValueError) as error:
            print(f"error: {error}", file=sys.stderr)
            return 2
    else:
        tasks = [ServoTask(args.start_q, args.goal_q)]
    # s over which the transition predicts a control's effect (for the diagnostics)
    horizon = None if trained is None else prediction_horizon(trained.get("data_generator"))
    meshcat = recorded_meshcat(args.meshcat)
    if args.out is not None:
        write_run_config(args.out, args, tasks_list=[dc.asdict(t) for t in tasks])
    image_period = args.log_image_period or (1 / 30 if args.tasks is None else 1.0)
    results, curves, sensitivity, bound = {}, {}, None, None
    rows = []
    conditions = [(c, p) for c in args.controller for p in args.perturbation]
    bar = tqdm(
        total=len(conditions) * len(tasks), desc="servo", unit="task", disable=len(tasks) == 1
    )
    for controller, perturbation in conditions:
        checkpoint = args.se3net_checkpoint if controller == "obs" else args.checkpoint
        log_path = None if args.out is None else args.out / f"{controller}_{perturbation}.mcap"
        try:
            loop = ServoLoop(
                controller,
                checkpoint,
                perturbation=PERTURBATIONS[perturbation],
                config=ServoConfig(
                    method=args.oracle_method,  # the oracle's; gn and bp are their own
                    max_speed=args.max_speed,
                    space=args.space,
                    speed=args.speed,
                    decay_fraction=args.decay_fraction,
                    controlled_joints=args.controlled_joints,
                ),
                device=resolve_device(args.device),
                meshcat=meshcat,
                log_path=log_path,
                log_image_period=image_period,
                pipelined=args.pipelined and controller != "oracle",
                render_at_model_size=not args.render_full_size,
            )
        except (CheckpointError, ValueError) as error:
            print(f"error: {error}", file=sys.stderr)
            return 2
        runs, errors = [], []
        try:
            if args.sensitivity and sensitivity is None and controller in ("gn", "bp"):
                measured = pose_sensitivity(loop, [t.goal for t in tasks], horizon)
                sensitivity = {"step_rad": measured.step, **measured.medians()}
                tqdm.write(sensitivity_table(sensitivity, measured.step))
            if args.encoder_bound and bound is None and controller in ("gn", "bp"):
                errors_deg = [
                    encoder_bound(loop, task, horizon, args.steps)
                    for task in tqdm(tasks, desc="encoder bound", unit="task", leave=False)
                ]
                bound = bound_summary(errors_deg)
                curves[("encoder bound", "none")] = errors_deg
                tqdm.write(bound_line(bound))
            for i, task in enumerate(tasks):
                steps = None
                if len(tasks) == 1:  # one task: its steps are the progress
                    steps = tqdm(
                        total=args.steps, desc=f"{controller}, {perturbation}", unit="step"
                    )
                result = loop.run(task, args.steps, args.realtime, steps.update if steps else None)
                if steps is not None:
                    steps.close()
                runs.append(result.summary())
                errors.append(result.errors_deg)
                rows += [
                    [controller, perturbation, i, step, *map(float, e), float(r)]
                    for step, (e, r) in enumerate(
                        zip(result.errors_deg, result.residuals, strict=True)
                    )
                ]
                bar.update(1)
        finally:
            loop.close()
        results[(controller, perturbation)] = runs
        curves[(controller, perturbation)] = errors
    bar.close()
    report = table(results, args.space, args.speed, args.pipelined, args.oracle_method)
    print(report)
    for (controller, perturbation), runs in results.items():
        for i, r in enumerate(runs):
            print(
                f"{controller}/{perturbation} task {i}: final error (deg) "
                + " ".join(f"{e:.2f}" for e in r["final_error_deg"])
                + (" ok" if r["success"] else " FAILED")
            )
    output = {f"{c}/{p}": runs for (c, p), runs in results.items()}
    if sensitivity is not None:
        output["sensitivity"] = sensitivity
    if bound is not None:
        output["encoder_bound"] = bound
    if args.out is not None:
        (args.out / "table.md").write_text(report + "\n")
        with open(args.out / "metrics.csv", "w", newline="") as f:
            writer = csv.writer(f)
            names = [f"error_deg_{j}" for j in range(7)]
            writer.writerow(["controller", "perturbation", "task", "step", *names, "residual"])
            writer.writerows(rows)
        plot(curves, args.out / "convergence.png")
    finish_run(args.out, output, meshcat, args.json)
    return 0


if __name__ == "__main__":
    sys.exit(main())
