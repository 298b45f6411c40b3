"""Training of the Dynamics-Nets (thesis 3.7): open-loop multi-step prediction across
each sequence, in a run folder that resumes exactly.

The run folder holds config.json, metrics.csv (a row per iteration; `METRIC_FIELDS`),
loss.png, checkpoints/last.pt and iteration_N.pt at each validation, and, at the end,
pose_space.png (the learned pose dimensions against the true cart position and pole
angle, thesis Fig. 3.12) and results.json. last.pt carries, beside the model and the
optimizer, the sampler's and the torch RNG's states: a run resumed from it
(`resume=True`) draws the same batches and noise as one that was never stopped.
"""

from __future__ import annotations

import dataclasses as dc
import json
import math
import time
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from learned_systems.common.checkpoints import (
    DYNAMICS_NET,
    DYNAMICS_NET_VERSION,
    read_tagged,
    save_dynamics_net,
)
from learned_systems.common.devices import module_device, on_device, resolve_device
from learned_systems.common.run_folder import RunFolder, read_csv, write_results
from learned_systems.dynamics.networks import (
    DynamicsNet,
    checked_window,
    mask_weights_by_label,
    multi_step_error,
    open_loop,
    pose_prediction_loss,
    pose_space_fit,
    random_windows,
)
from learned_systems.flow.datasets import Sequences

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
the validation ones but every `val_every`; val_masks says, per true label, its pixels'
largest mean weight on a mask and which mask: "background 1.00@0 cart 0.98@1 ...")."""


@dc.dataclass
class DynamicsTrainConfig:
    """How a Dynamics-Net is trained (its architecture and losses: DynamicsNetConfig)."""

    iterations: int = 1500
    """Optimizer steps."""
    batch_size: int = 8
    """Sequences per step."""
    learning_rate: float = 1e-3
    """Adam's step size."""
    val_every: int = 250
    """Iterations between validations, each with a checkpoint."""
    seed: int = 0
    """Seeds the batches' order and the initial weights."""
    freeze_encoder: bool = False
    """Train the transition only; the encoder (from an earlier run, --encoder-from) is held
    in eval mode. Needs no warm-up (warmup_iterations 0)."""
    pose_only: bool = False
    """With freeze_encoder: encode the training split once and train the transition on
    its pose predictions alone (transition_pose_loss; no images per iteration)."""
    window: int | None = None
    """With pose_only: runs of this many consecutive frames from random starts (W - 2
    predicted steps; MPPI's horizon + 2) instead of whole sequences."""
    device: str = "auto"
    """Where the network trains: auto (CUDA if available), cpu or cuda."""


@torch.no_grad()
def encode_split(model: DynamicsNet, data: Sequences) -> tuple[torch.Tensor, torch.Tensor]:
    """(poses (N, T, P), the transition's controls (N, T − 1, m)) of every sequence."""
    poses, controls = [], []
    model.eval()
    device = module_device(model)
    for batch in tqdm(torch.utils.data.DataLoader(data, 64), desc="encoding", unit="batch"):
        batch = on_device(batch, device)
        b, t = batch["clouds"].shape[:2]
        poses.append(model.encode(batch["clouds"].flatten(0, 1))[0].view(b, t, -1))
        controls.append(model.scaled_controls(batch["controls"]))
    return torch.cat(poses), torch.cat(controls)


def mask_summary(weights: dict) -> str:
    """mask_weights_by_label's {label: [weight per mask]} as "label w@k ..." with each
    label's largest weight and its mask."""
    return " ".join(f"{name} {max(w):.2f}@{int(np.argmax(w))}" for name, w in weights.items())


def no_motion_loss(batch: dict, anchor: int = 1) -> float:
    """The flow loss of predicting no motion on the frames the transition predicts (2..T-1):
    the level a model must beat."""
    from learned_systems.flow.losses import normalized_3d_loss

    flows, valid = batch["flows"][:, 2:], batch["clouds"][:, anchor, 2] > 0
    zero = torch.zeros_like(flows[:, 0])
    return float(
        torch.stack([normalized_3d_loss(zero, flows[:, i], valid) for i in range(flows.shape[1])])
        .mean()
        .item()
    )


class LoaderStream:
    """The training sequences as `DataLoader(shuffle=True, drop_last=True)` with a seeded
    generator serves them, epoch after epoch, with a state that resumes the stream where
    it was: the generator's state before the epoch's iterator was made, the batches taken
    from it, and the generator's state now."""

    def __init__(self, data, batch_size: int, generator: torch.Generator):
        self.generator = generator
        self.loader = torch.utils.data.DataLoader(
            data, batch_size, shuffle=True, generator=generator, drop_last=True
        )
        self._new_epoch()

    def _new_epoch(self) -> None:
        self.epoch_start, self.taken = self.generator.get_state(), 0
        self.batches = iter(self.loader)

    def next(self) -> dict:
        try:
            batch = next(self.batches)
        except StopIteration:
            self._new_epoch()
            batch = next(self.batches)
        self.taken += 1
        return batch

    def state(self) -> dict:
        return {
            "epoch_start": self.epoch_start,
            "taken": self.taken,
            "now": self.generator.get_state(),
        }

    def load_state(self, state: dict) -> None:
        """Remakes the epoch's iterator and takes its first batches again (loading them:
        at most an epoch's worth), so that the next batch is the one a straight run gets."""
        self.generator.set_state(state["epoch_start"])
        self._new_epoch()
        for _ in range(state["taken"]):
            next(self.batches)
        self.taken = state["taken"]
        self.generator.set_state(state["now"])


def _plain(config: dict) -> dict:
    """A config dict as JSON has it (tuples as lists), to compare saved and new configs."""
    return json.loads(json.dumps(config))


def _metric_row(row: dict) -> dict:
    """A metrics.csv row read back as `train_dynamics` wrote it: numbers as numbers, the
    columns left empty absent."""
    parsed = {}
    for key, value in row.items():
        if value in ("", None):
            continue
        try:
            parsed[key] = float(value)
        except ValueError:
            parsed[key] = value
    return parsed


def train_dynamics(
    model: DynamicsNet,
    data_dir: str | Path | list[str | Path],
    out: str | Path,
    config: DynamicsTrainConfig,
    resume: bool = False,
    run_options: dict | None = None,
) -> dict:
    """Trains `model` on the data set's sequences (several data sets' as one: `Sequences`)
    into the run folder `out` (see the module doc); returns the results (also in
    results.json). `resume`: continue the run whose checkpoints/last.pt is in `out` (the
    model must have its config); without it a folder that holds a run is refused.
    `run_options`: what config.json records beside the two configs (the command line).
    Raises DatasetError for a missing or damaged data set, ValueError for a bad window or a
    resume that does not match."""
    run = RunFolder(out, resume)
    out, checkpoint_path = run.path, run.last
    device = resolve_device(config.device)
    train, val = Sequences(data_dir, "train"), Sequences(data_dir, "val")
    checked_window(config.window, train.frames)  # before the encoding pass, not after
    saved = None
    if run.resuming:
        saved = read_tagged(checkpoint_path, DYNAMICS_NET, DYNAMICS_NET_VERSION, "Dynamics-Net")
        if _plain(saved["config"]) != _plain(dc.asdict(model.config)):
            raise ValueError(f"{checkpoint_path} holds another model: resume it with its options")
        if "sampler" not in saved:
            raise ValueError(f"{checkpoint_path} has no sampler state (an exported checkpoint)")
    model.to(device)
    trained = [p for p in model.parameters() if p.requires_grad]
    optimizer = torch.optim.Adam(trained, lr=config.learning_rate)
    run.write_config(
        {**(run_options or {}), "train": dc.asdict(config), "model": dc.asdict(model.config)}
    )
    generator = torch.Generator().manual_seed(config.seed)
    stream = LoaderStream(train, config.batch_size, generator)
    val_batch = on_device(next(iter(torch.utils.data.DataLoader(val, 32))), device)
    no_motion = no_motion_loss(val_batch)
    start, wall_before, rows = 0, 0.0, []
    if saved is not None:
        model.load_state_dict(saved["model"])
        optimizer.load_state_dict(saved["optimizer"])
        start, wall_before = saved["iteration"], saved["wall_s"]
        stream.load_state(saved["sampler"])
    encoded = encode_split(model, train) if config.pose_only else None  # the run's weights
    if saved is not None:
        torch.set_rng_state(saved["torch_rng"])  # last: loading data draws from it
    metrics = run.log("metrics.csv", METRIC_FIELDS, "iteration", start)
    if saved is not None:
        rows = [_metric_row(r) for r in read_csv(out / "metrics.csv")]
    clock = time.perf_counter()
    bar = tqdm(
        range(start, config.iterations),
        initial=start,
        total=config.iterations,
        desc=f"dynamics-net ({model.config.transition})",
        unit="it",
    )
    for iteration in bar:
        model.train()
        if config.freeze_encoder:
            model.encoder.eval()
        if encoded is not None:
            poses, controls = random_windows(*encoded, config.batch_size, config.window, generator)
            prediction = pose_prediction_loss(open_loop(model.transition, poses, controls), poses)
            losses = {"transition_pose_loss": prediction, "loss": prediction}
        else:
            losses = model.sequence_losses(
                on_device(stream.next(), device),
                warmup=iteration < model.config.warmup_iterations,
                residual_part=iteration >= model.config.residual_part_start,
            )
        optimizer.zero_grad()
        losses["loss"].backward()
        optimizer.step()
        if not config.freeze_encoder:  # a frozen encoder's masks stay as trained
            model.sharpener.step()
        done = iteration + 1
        row = {"iteration": done, "wall_s": wall_before + time.perf_counter() - clock}
        row.update({k: v.item() for k, v in losses.items()})
        if done % config.val_every == 0 or done == config.iterations:
            model.eval()
            with torch.no_grad():
                val_losses = model.sequence_losses(val_batch)
            row["val_flow_loss"] = val_losses["flow_loss"].item()
            row["val_encoder_flow_loss"] = val_losses["encoder_flow_loss"].item()
            row["val_masks"] = mask_summary(mask_weights_by_label(model, val_batch))
            resume_state = {
                "wall_s": row["wall_s"],
                "sampler": stream.state(),
                "torch_rng": torch.get_rng_state(),
            }
            for name in ("last.pt", f"iteration_{done:06d}.pt"):
                save_dynamics_net(
                    out / "checkpoints" / name, model, done, optimizer, extra=resume_state
                )
            bar.write(
                f"iteration {done}: val {row['val_flow_loss']:.4f} "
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
    bar.close()
    plot_losses(rows, out / "loss.png", no_motion)
    model.eval()
    fit = pose_space_fit(model, val)
    plot_pose_space(fit, out / "pose_space.png")
    last = rows[-1] if rows else {}
    results = {
        "iterations": config.iterations,
        "wall_s": last.get("wall_s", 0.0),
        "final_train_flow_loss": last.get("flow_loss"),
        "final_val_flow_loss": last.get("val_flow_loss"),
        "final_val_encoder_flow_loss": last.get("val_encoder_flow_loss"),
        "val_no_motion_flow_loss": no_motion,
        "pose_space_fit": {k: v for k, v in fit.items() if not k.startswith("_")},
        "mask_weights_by_label": mask_weights_by_label(model, val_batch),
    }
    if config.pose_only:  # the transition's open-loop error on the encoded validation split
        error = multi_step_error(model.transition, *encode_split(model, val))
        results["val_pose_error_by_step"] = error.tolist()
    write_results(out, results)
    return results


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


def plot_losses(rows: list[dict], path: Path, no_motion: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    it = [r["iteration"] for r in rows]
    for key, label in (
        ("flow_loss", "flow loss (train)"),
        ("encoder_flow_loss", "encoder flow loss (train)"),
        ("pose_loss", "pose consistency (train)"),
        ("transition_pose_loss", "transition pose prediction (train)"),
    ):
        ax.semilogy(it, [max(r.get(key, math.nan), 1e-9) for r in rows], lw=0.6, label=label)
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
