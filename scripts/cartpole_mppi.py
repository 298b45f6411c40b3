#!/usr/bin/env python3
"""Swing up and balance the cart-pole with MPPI (thesis 3.7, Table 3.3), the rollouts on a
model: `ground_truth` simulates Drake's own cart-pole plant on the true state; `exact`
steps the plant's equations batched in torch (the same states, at the learned models'
sample counts; not in the thesis); `linear` and
`recurrent` roll out a trained Dynamics-Net (scripts/train_dynamics.py) in its learned
pose space, fed from the camera alone, towards the encoded image of the balanced pole.

Examples:
  python scripts/cartpole_mppi.py --model ground_truth --runs 3 --out runs/cartpole_gt
  python scripts/cartpole_mppi.py --model ground_truth linear recurrent --runs 3 \
      --out runs/cartpole  # the shipped Dynamics-Nets
  python scripts/cartpole_mppi.py --model linear \
      --linear-checkpoint runs/dynamics_linear/checkpoints/last.pt --out runs/cartpole_mine

Each run starts at rest with the cart at the centre and the pole hanging (--start-deg 180,
a swing-up) or --start-deg degrees from upright (a balance), and lasts --steps control
steps of 0.02 s.
The run folder (--out DIR) holds config.json, results.json, table.md (the layout of
Table 3.3), metrics.csv (every step's state, force and cost), trajectories.png and one
MCAP log per run (/cartpole/state, /cartpole/force).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses as dc
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

from diagrams.cartpole.scene import DT, angle_from_upright, upright_state
from diagrams.cli import (
    add_config_arguments,
    config_changes,
    existing_file,
    finite_float,
    gain,
    output_folder,
    positive_float,
    positive_int,
    script_parser,
)
from diagrams.sim.meshcat_tools import recorded_meshcat, write_run_config
from learned_systems.common.checkpoints import load_dynamics_net
from learned_systems.common.devices import add_device_argument, resolve_device
from learned_systems.common.presets import preset
from learned_systems.common.run_folder import finish_run
from learned_systems.dynamics.cartpole_control import (
    BALANCE_DEG,
    LEARNED_RATE_GAIN,
    MPPI_PRESETS,
    RAIL,
    THESIS_TABLE_3_3,
    CartPoleLoop,
    exact_controller,
    ground_truth_controller,
    learned_controller,
)
from learned_systems.dynamics.mppi import MPPIConfig
from learned_systems.dynamics.networks import (
    SHIPPED_DYNAMICS_NET,
    SHIPPED_RECURRENT_DYNAMICS_NET,
    DynamicsNet,
)

MODELS = ("ground_truth", "exact", "linear", "recurrent")

MPPI_FLAGS = {
    "ground_truth": (
        "",
        {"samples": positive_int, "horizon": positive_int, "temperature": positive_float},
        "MPPI on Drake's plant (--model ground_truth)",
    ),
    "exact": (
        "exact-",
        {"samples": positive_int, "horizon": positive_int, "effective_fraction": gain},
        "MPPI on the plant's equations in torch (--model exact)",
    ),
    "learned": (
        "learned-",
        {"samples": positive_int, "horizon": positive_int, "temperature": positive_float},
        "MPPI in a Dynamics-Net's pose space (--model linear, recurrent)",
    ),
}
"""Each MPPI preset's flags: (prefix, MPPIConfig fields, heading), defaults the preset's."""


def parse_args(argv=None) -> argparse.Namespace:
    parser = script_parser(__doc__)
    parser.add_argument("--model", nargs="+", choices=MODELS, default=["ground_truth"])
    parser.add_argument(
        "--runs", type=positive_int, default=1, help="runs per model (seeds 0..N-1)"
    )
    parser.add_argument("--steps", type=positive_int, default=300, help="control steps of 0.02 s")
    parser.add_argument(
        "--start-deg",
        type=finite_float,
        default=180.0,
        help="the pole's start, degrees from upright, at rest (180: hanging, a swing-up)",
    )
    for preset_name, (prefix, fields, title) in MPPI_FLAGS.items():
        group = parser.add_argument_group(title)
        add_config_arguments(group, MPPIConfig, fields, MPPI_PRESETS[preset_name], prefix)
    parser.add_argument(
        "--linear-checkpoint",
        type=existing_file,
        default=SHIPPED_DYNAMICS_NET,
        help="Dynamics-Net with a Linear transition (default: the shipped one)",
    )
    parser.add_argument(
        "--recurrent-checkpoint",
        type=existing_file,
        default=SHIPPED_RECURRENT_DYNAMICS_NET,
        help="Dynamics-Net with a Recurrent transition (default: the shipped one)",
    )
    parser.add_argument(
        "--rate-gain",
        type=gain,
        default=LEARNED_RATE_GAIN,
        help="low-pass gain in (0, 1] of the learned models' differenced pose rate (1: none)",
    )
    parser.add_argument(
        "--reset-memory",
        action="store_true",
        help="the Recurrent model's state started afresh at each frame from the last two "
        "poses (its GRU memory zero, as its training rollouts start), not updated by it",
    )
    add_device_argument(parser)
    parser.add_argument("--meshcat", action="store_true")
    parser.add_argument("--out", type=output_folder, metavar="DIR", help="run folder")
    return parser.parse_args(argv)


def load_networks(args, device) -> dict[str, DynamicsNet]:
    """The learned models asked for, by name, on `device`; ValueError for a checkpoint
    that is not a Dynamics-Net or whose transition is of the other kind."""
    networks = {}
    for model in ("linear", "recurrent"):
        if model in args.model:
            path = getattr(args, f"{model}_checkpoint")
            network = load_dynamics_net(path, device)
            if network.config.transition != model:
                raise ValueError(
                    f"--{model}-checkpoint {str(path)!r} holds a {network.config.transition} "
                    "transition"
                )
            networks[model] = network
    return networks


def start_state(degrees_from_upright: float) -> np.ndarray:
    """Cart at the centre, everything at rest, the pole `degrees_from_upright` off."""
    return upright_state() + np.array([0.0, np.radians(degrees_from_upright), 0.0, 0.0])


def table(results: dict, args) -> str:
    lines = [
        "| model | # rollouts | length | av. cost (true state) | balanced | control Hz "
        "| thesis (rollouts x length, loss, Hz) |",
        "|---|---|---|---|---|---|---|",
    ]
    for model, runs in results.items():
        counts = runs[0]["rollouts"]
        costs = [r["average_cost"] for r in runs]
        hz = [r["control_hz"] for r in runs]
        balanced = sum(r["balanced"] for r in runs)
        cost = f"{np.mean(costs):.2f} ± {np.std(costs):.2f}"
        lines.append(
            f"| {model} | {counts[0]} | {counts[1]} | {cost} "
            f"| {balanced}/{len(runs)} | {np.median(hz):.1f} | {THESIS_TABLE_3_3[model]} |"
        )
    return "\n".join(lines)


def plot(trajectories: dict, path: Path) -> None:
    """Pole angle from upright, cart position and velocity over time: one colour per
    model, one line per seed; dashed, the balance test's bounds
    (`BALANCE_DEG`, `RAIL`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    models = list(dict.fromkeys(model for model, _ in trajectories))
    colours = {model: f"C{i}" for i, model in enumerate(models)}
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    labelled = set()
    for (model, _seed), states in trajectories.items():
        t = np.arange(1, len(states) + 1) * DT
        off = np.degrees(angle_from_upright(states[:, 1]))
        label = None if model in labelled else model
        labelled.add(model)
        for axis, values in zip(axes, (off, states[:, 0], states[:, 2]), strict=True):
            axis.plot(t, values, lw=1, alpha=0.8, color=colours[model], label=label)
    for axis, bound in ((axes[0], BALANCE_DEG), (axes[1], RAIL)):
        for sign in (-1, 1):
            axis.axhline(sign * bound, color="0.5", lw=0.8, ls="--")
    axes[0].set_ylabel("pole from upright (deg)")
    axes[1].set_ylabel("cart x (m)")
    axes[2].set_ylabel("cart velocity (m/s)")
    axes[2].set_xlabel("time (s)")
    axes[0].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv=None) -> int:
    args = parse_args(argv)
    device = resolve_device(args.device)
    try:
        networks = load_networks(args, device)
    except ValueError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    meshcat = recorded_meshcat(args.meshcat)
    configs = {
        name: preset(MPPI_PRESETS, name, **config_changes(args, list(fields), prefix))
        for name, (prefix, fields, _) in MPPI_FLAGS.items()
    }
    configs["linear"] = configs["recurrent"] = configs.pop("learned")
    if args.out is not None:
        write_run_config(args.out, args, mppi={m: dc.asdict(configs[m]) for m in args.model})
    results, trajectories, rows = {}, {}, []
    bar = tqdm(total=len(args.model) * args.runs, desc="runs", unit="run")
    for model in args.model:
        results[model] = []
        for seed in range(args.runs):
            log = None if args.out is None else args.out / f"{model}_{seed}.mcap"
            config = configs[model]
            if model == "ground_truth":
                controller, observer = ground_truth_controller(config, seed), None
            elif model == "exact":
                controller = exact_controller(config, seed, device)
                observer = None
            else:
                controller, observer = learned_controller(
                    networks[model], config, seed, args.rate_gain, not args.reset_memory
                )
            loop = CartPoleLoop(
                controller, observer, cameras=observer is not None, log_path=log, meshcat=meshcat
            )
            try:
                result = loop.run(start_state(args.start_deg), args.steps)
            finally:
                loop.close()
            rollouts = [config.samples, config.horizon]
            results[model].append({"seed": seed, "rollouts": rollouts, **result.summary()})
            trajectories[(model, seed)] = result.states
            for k, (x, u, c) in enumerate(
                zip(result.states, result.forces, result.costs, strict=True)
            ):
                rows.append([model, seed, k, *map(float, x), float(u[0]), float(c)])
            bar.set_postfix_str(f"{model} cost {result.average_cost:.2f}")
            bar.update(1)
    bar.close()
    report = table(results, args)
    print(report)
    if args.out is not None:
        (args.out / "table.md").write_text(report + "\n")
        with open(args.out / "metrics.csv", "w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(
                ["model", "seed", "step", "x", "theta", "xdot", "thetadot", "force", "cost"]
            )
            writer.writerows(rows)
        plot(trajectories, args.out / "trajectories.png")
    finish_run(args.out, results, meshcat)
    return 0


if __name__ == "__main__":
    sys.exit(main())
