"""Training of the flow models: configs, the loop (with exact resume), metrics and plots.

A run folder holds `config.json`, `metrics.csv` (one row per logged step), `val.csv`,
`checkpoints/last.pt` (model, optimizer, sharpening schedule, RNG state, configs, format
version: `checkpoints.save_flow_model`) and `loss.png`. Resuming continues
bit-identically on the CPU: batches are drawn from per-epoch permutations seeded by
(seed, epoch), and the torch RNG is restored.
"""

from __future__ import annotations

import dataclasses as dc
import math
import time
import warnings
from pathlib import Path

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from diagrams.data.format import read_meta
from learned_systems.common.checkpoints import EXPORTABLE_FIELDS, load_flow_model, save_flow_model
from learned_systems.common.devices import module_device, on_device, resolve_device
from learned_systems.common.run_folder import RunFolder, read_csv
from learned_systems.flow.datasets import FlowPairs
from learned_systems.flow.losses import FLOW_BALANCES, flow_errors, training_loss
from learned_systems.flow.networks import (
    MODELS,
    ModelConfig,
    SE3Net,
    SE3PoseNet,
    input_conv,
    make_model,
    mask_decoder,
)

TRAINED_PARTS = {"all": None, "mask_decoder": mask_decoder, "input_conv": input_conv}
"""`TrainConfig.trained`: the part of the model trained, everything else frozen."""
TRAINING_KEYS = (
    "cloud",
    "next_cloud",
    "control",
    "flow",
    "joint_angles",
    "next_joint_angles",
)
"""The pair fields a training step reads (`batch_keys` adds the labels it may need)."""
BATCH_KEYS = TRAINING_KEYS + ("true_flow",)
"""The pair fields an evaluation reads: the training fields and the exact flow."""


METRIC_COLUMNS = [
    "iteration",
    "loss",
    "flow_loss",
    "pose_loss",
    "gamma",
    "sigma",
    "samples_per_s",
    "mask_loss",
    "learning_rate",
    "link_flow_loss",
]
"""The columns of a training run's metrics.csv, one row per logged step."""
VALIDATION_COLUMNS = ["iteration", "flow_mse_cm2", "flow_rmse_cm"]
"""The columns of a training run's val.csv, one row per evaluation (`evaluate_pairs`)."""


@dc.dataclass
class TrainConfig:
    model: str = "se3posenet"
    resolution: tuple[int, int] = (240, 320)
    """The network's input (H, W): the stored images subsampled, so it must divide them
    evenly."""
    batch_size: int = 16
    learning_rate: float = 1e-4
    """Adam's learning rate."""
    iterations: int = 100_000
    """Training steps of one batch each."""
    anneal_iterations: int = 0
    """Over the run's last N iterations the learning rate falls linearly from
    `learning_rate` to `ANNEAL_FLOOR` of it (`learning_rate_at`); 0: constant."""
    width: int = 32
    """The first conv layer's channels (the others scale with it)."""
    fc_width: int = 128
    num_masks: int = 8
    """K, the masks and SE(3)s (8 for the Baxter, 3 for the boxes)."""
    se3_kind: str = "axis_angle"
    local_deltas: bool = False
    """SE3-Pose-Nets: the transition's deltas in each pose's frame (`ModelConfig`)."""
    mask_stride: int = 1
    """Masks decoded at 1/mask_stride of the input resolution (`ModelConfig`)."""
    input_fold: int = 1
    """The encoder folds input_fold × input_fold pixel blocks into channels first
    (`ModelConfig.input_fold`)."""
    kernel_sizes: tuple[int, ...] = (3, 3, 3, 3, 3)
    """The conv encoder's kernel size per stage (`ModelConfig.kernel_sizes`)."""
    pose_grid: tuple[int, int] = (3, 4)
    """SE3-Pose-Nets: the grid the bottleneck is pooled to for the pose head
    (`ModelConfig.pose_grid`; its own size: the whole map)."""
    kinematic_chain: bool = False
    """SE3-Pose-Nets: each link's pose relative to the one before (`ModelConfig`)."""
    mask_mean_centers: bool = False
    """SE3-Pose-Nets: each pose centred on its mask's mean point (`ModelConfig`)."""
    center_offsets: bool = True
    """With mask_mean_centers: a predicted offset from the mask's mean (`ModelConfig`)."""
    trained: str = "all"
    """The parameters trained (`TRAINED_PARTS`): "all"; or one part of an SE3-Net or
    SE3-Pose-Net, everything else frozen with its BatchNorm statistics: "mask_decoder",
    the masks' decoder, a fine-tune that adapts the masks (to a new `mask_stride`, say)
    and keeps the poses and their transition as they were; "input_conv", the encoder's
    first conv (`networks.input_conv`), a fine-tune that teaches a folded export
    (`checkpoints.export_flow_model(input_fold=...)`) the pixels its fold added and changes nothing
    downstream of them."""
    consistency_weight: float = 10.0
    """Weight of the pose-consistency term L_p, summed over each pose's 12 entries (10, the
    thesis's; the authors' code averages over the entries and halves, so their 10 is 10/24
    here; `losses.pose_consistency_loss`)."""
    mask_supervision: float = 0.0
    """Weight of `losses.mask_label_loss` (the masks against the simulator's link labels,
    mask k for label k) in the training loss; 0: the thesis's unsupervised masks. Models
    with masks only (SE3-Nets, SE3-Pose-Nets); the labels are used in training only."""
    relative_consistency: bool = False
    """Each part's pose-consistency error relative to its own predicted motion
    (`losses.pose_consistency_loss(relative=True)`; ours, beyond the thesis)."""
    consistency_into_deltas: bool = False
    """The pose-consistency gradient also reaches the transition's deltas (the authors'
    code's default); False: the thesis's, no gradient into Δp."""
    link_flow_weight: float = 0.0
    """Weight of `losses.link_relative_flow_loss` (each moving link's flow error relative
    to its own motion, every link of every pair alike; ours, beyond the thesis: small
    wrist motions then count as much as the shoulders'); it reads the simulator's link
    labels in training only. 0: the thesis's loss."""
    link_flow_centred: bool = False
    """The link loss on each link's flow less its mean (`link_relative_flow_loss(centred=
    True)`): what it fits is each link's turn about its centroid (ours)."""
    flow_balance: str = "points"
    """How the flow loss weighs the batch (`losses.FLOW_BALANCES`): "points", the thesis's
    mean over all moving points; "pairs", each pair's own mean, then the mean over pairs
    (ours: pairs where only the wrist moves weigh as much as whole-arm motions)."""
    schedule_iterations: int = 100_000
    """The sharpening schedule (γ +1 per 500, σ +0.01 per 1000 iterations) is stretched
    by iterations / schedule_iterations, so a short run sharpens as a full one does."""
    depth_noise: str | None = None
    association_noise: str | None = None
    train_pairs: int = 0
    """Train on the first N training pairs only; 0: every one."""
    val_pairs: int = 512
    log_every: int = 25
    eval_every: int = 500
    checkpoint_every: int = 500
    preload: bool = False
    """Load every training pair into memory once (fast steps on small images)."""
    loader_workers: int = 2
    seed: int = 0
    device: str = "auto"
    """'auto' (CUDA when available, else the CPU), 'cpu' or 'cuda'."""


CPU_PRESET = TrainConfig(
    resolution=(60, 80),
    batch_size=16,
    learning_rate=3e-4,
    iterations=3000,
    width=12,
    fc_width=96,
    preload=True,
    eval_every=500,
)
PRESETS = {
    "paper": TrainConfig(),
    "cpu": CPU_PRESET,
    "cpu_servo": dc.replace(
        CPU_PRESET,
        learning_rate=1e-3,
        iterations=4500,
        schedule_iterations=4500,
        mask_supervision=0.1,
        local_deltas=True,
    ),
}
"""`paper`: the thesis's (240×320, 100K iterations; for a GPU). `cpu`: this project's
60×80, width-12 budget for every model's flow table (3000 iterations, lr 3e-4: at 1e-3
the SE3-Net's training collapses on two seeds of three, docs/results/flow_baxter.md;
about 18 min of training for an SE3-Pose-Net on 2 cores).
`cpu_servo`: an SE3-Pose-Net that servoes the Baxter in its masks' centroid space (masks
also fitted to the link labels, local deltas, 4500 iterations at lr 1e-3, which every
shipped SE3-Pose-Net's recipe was made with; about 15 min with the loading on 2 cores)."""


ANNEAL_FLOOR = 0.01
"""The fraction of `learning_rate` that an annealed run ends at."""


def learning_rate_at(config: TrainConfig, iteration: int) -> float:
    """The learning rate of the step that follows `iteration` steps: constant, then, over
    the last `anneal_iterations`, linearly down to ANNEAL_FLOOR · learning_rate."""
    remaining = config.iterations - iteration
    if remaining >= config.anneal_iterations:
        return config.learning_rate
    fraction = remaining / config.anneal_iterations  # 1 at the anneal's start, → 0
    return config.learning_rate * (ANNEAL_FLOOR + (1 - ANNEAL_FLOOR) * fraction)


def model_config(config: TrainConfig, meta) -> ModelConfig:
    scale = config.iterations / config.schedule_iterations
    return ModelConfig(
        num_masks=config.num_masks,
        width=config.width,
        fc_width=config.fc_width,
        control_dim=len(meta.control_names),
        joint_dim=len(meta.joint_names),
        se3_kind=config.se3_kind,
        local_deltas=config.local_deltas,
        mask_stride=config.mask_stride,
        input_fold=config.input_fold,
        kernel_sizes=tuple(config.kernel_sizes),
        pose_grid=tuple(config.pose_grid),
        kinematic_chain=config.kinematic_chain,
        mask_mean_centers=config.mask_mean_centers,
        center_offsets=config.center_offsets,
        gamma_every=max(1, round(500 * scale)),
        sigma_every=max(1, round(1000 * scale)),
    )


def warn_schedule_change(saved: dict, mcfg: ModelConfig, iteration: int) -> None:
    """Warns when a resumed run's sharpening schedule differs from the checkpoint's: the
    schedule is stretched by iterations / schedule_iterations, so resuming with more
    iterations and the same schedule_iterations re-stretches it and γ steps back."""
    fields = ("gamma_every", "sigma_every")
    if all(saved.get(f, getattr(mcfg, f)) == getattr(mcfg, f) for f in fields):
        return
    before = min(1 + iteration // saved["gamma_every"], saved["gamma_max"])
    after = min(1 + iteration // mcfg.gamma_every, mcfg.gamma_max)
    warnings.warn(
        f"resuming at iteration {iteration} with another sharpening schedule: γ +1 every "
        f"{mcfg.gamma_every} iterations instead of {saved['gamma_every']}, so γ goes from "
        f"{before:g} to {after:g} (keep iterations / schedule_iterations as the run had it to "
        "continue its schedule)",
        stacklevel=2,
    )


def check_architecture(checkpoint_path: Path, saved: dict, mcfg: ModelConfig) -> None:
    """ValueError, naming the option to pass, when the model config `saved` of the
    checkpoint a run resumes from has another input fold, mask stride, encoder kernel
    sizes, kinematic chain or pose centres than the run's."""
    defaults = ModelConfig()
    fields = (
        "kernel_sizes",
        "pose_grid",
        "kinematic_chain",
        "mask_mean_centers",
        "center_offsets",
    )
    for field in (*EXPORTABLE_FIELDS, *fields):
        had, has = saved.get(field, getattr(defaults, field)), getattr(mcfg, field)
        if isinstance(has, tuple):
            had, has = tuple(had), tuple(has)
        if had == has:
            continue
        flag = f"--{field.replace('_', '-')}"
        if isinstance(had, bool):
            option = f"{'with' if had else 'without'} {flag}"
        else:
            option = f"with {flag} {' '.join(map(str, had)) if isinstance(had, tuple) else had}"
        export = (
            ", or export it at the new value first (checkpoints.export_flow_model)"
            if field in EXPORTABLE_FIELDS
            else ""
        )
        raise ValueError(
            f"{checkpoint_path} has {field} {had}, this run {has}: resume it {option}{export}"
        )


def batch_keys(config: TrainConfig) -> tuple[str, ...]:
    """The pair fields a training step of `config` reads."""
    labelled = config.mask_supervision > 0 or config.link_flow_weight > 0
    return TRAINING_KEYS + (("labels",) if labelled else ())


def preload_pairs(
    data: FlowPairs,
    limit: int = 0,
    workers: int = 2,
    desc: str = "loading",
    progress: bool = True,
    keys: tuple[str, ...] = BATCH_KEYS,
    pack=None,
) -> dict:
    """Every pair (or the first `limit`) as stacked tensors of `keys` (labels as uint8),
    filled in place: the peak memory is the result's (at 120x160 the Baxter set's 15,400
    training pairs take 14.5 GB stacked in full), not twice it. `pack(key, batch)`, when
    given, is what is stored of each loaded batch of a field (`PreloadedPairs`)."""
    size = min(limit, len(data)) if limit else len(data)
    if size == 0:
        raise ValueError(f"{desc}: the data set's split holds no pairs")
    loader = torch.utils.data.DataLoader(
        torch.utils.data.Subset(data, range(size)), batch_size=64, num_workers=workers
    )
    stacked, start = {}, 0
    for batch in tqdm(loader, desc=desc, unit="batch", leave=False, disable=not progress):
        count = len(batch[keys[0]])
        for key in keys:
            value = batch[key].to(torch.uint8) if key == "labels" else batch[key]
            value = pack(key, value) if pack else value
            if key not in stacked:
                stacked[key] = torch.empty((size, *value.shape[1:]), dtype=value.dtype)
            stacked[key][start : start + count] = value
        start += count
    return stacked


class PreloadedPairs:
    """A split's training pairs in memory, stored compactly, each batch expanded exactly:
    a cloud as its depth z alone, x and y restored as the served pixel's ray times z
    (`FlowPairs.cloud_rays`, the float32 product `depth_to_organized_cloud` makes); with
    `grid_stride` s > 1 the flow and the labels on every s-th pixel alone, all that
    `losses.training_loss(grid_stride=s)` reads, and zero elsewhere in a batch. At 240x320
    with s = 4 a pair of the Baxter set takes 0.68 MB against 3.8 MB stacked in full, so
    all 15,400 of its training pairs fit in 10.4 GB."""

    CLOUDS = ("cloud", "next_cloud")
    ON_GRID = ("flow", "labels")

    def __init__(
        self,
        data: FlowPairs,
        keys: tuple[str, ...],
        limit: int = 0,
        grid_stride: int = 1,
        workers: int = 2,
        progress: bool = True,
    ):
        self.grid_stride, self.shape = grid_stride, data.resolution
        self.rays = torch.from_numpy(np.array(data.cloud_rays))
        self.stored = preload_pairs(
            data, limit, workers, "loading train", progress, keys, self._pack
        )

    def _pack(self, key: str, value: torch.Tensor) -> torch.Tensor:
        if key in self.CLOUDS:
            return value[:, 2].clone()
        if key in self.ON_GRID and self.grid_stride > 1:
            return value[..., :: self.grid_stride, :: self.grid_stride].clone()
        return value

    def __len__(self) -> int:
        return len(next(iter(self.stored.values())))

    def batch(self, idx: torch.Tensor) -> dict[str, torch.Tensor]:
        """The pairs `idx` as `FlowPairs` serves them (stacked; labels as uint8)."""
        out = {}
        for key, stored in self.stored.items():
            value = stored[idx]
            if key in self.CLOUDS:
                value = torch.cat([self.rays * value[:, None], value[:, None]], dim=1)
            elif key in self.ON_GRID and self.grid_stride > 1:
                full = value.new_zeros((*value.shape[:-2], *self.shape))
                full[..., :: self.grid_stride, :: self.grid_stride] = value
                value = full
            out[key] = value
        return out


class BatchStream:
    """Deterministic batches: epoch e draws a permutation seeded by (seed, e)."""

    def __init__(self, size: int, batch_size: int, seed: int):
        self.size, self.batch_size, self.seed = size, batch_size, seed
        self.per_epoch = max(size // batch_size, 1)

    def indices(self, iteration: int) -> torch.Tensor:
        epoch, step = divmod(iteration, self.per_epoch)
        generator = torch.Generator().manual_seed(self.seed * 1_000_003 + epoch)
        permutation = torch.randperm(self.size, generator=generator)
        return permutation[step * self.batch_size : (step + 1) * self.batch_size]


def evaluate_pairs(model, pairs: dict, batch_size: int = 32) -> dict:
    """Flow MSE (cm², over points moving > 1 mm) and RMSE of a model on stacked pairs
    (on the model's device)."""
    model.eval()
    device = module_device(model)
    total, count = 0.0, 0
    with torch.no_grad():
        for start in range(0, len(pairs["cloud"]), batch_size):
            batch = on_device({k: v[start : start + batch_size] for k, v in pairs.items()}, device)
            out = model(batch)
            s, n = flow_errors(out["flow"], batch["true_flow"], batch["cloud"][:, 2] > 0)
            total += float(s.sum())
            count += int(n.sum())
    return flow_metrics(total, count)


def flow_metrics(total: float, count: int) -> dict:
    """The flow table's entry from `losses.flow_errors`' sums over the pairs: MSE (cm²),
    RMSE (cm) and the moving points counted."""
    mse = total / max(count, 1)
    return {"flow_mse_cm2": mse, "flow_rmse_cm": float(np.sqrt(mse)), "moving_points": count}


def lowest_validation_error(val_file: Path) -> float:
    """The lowest flow MSE (cm²) in a run's val.csv; infinity when it holds none."""
    return min((float(row["flow_mse_cm2"]) for row in read_csv(val_file)), default=math.inf)


def train(
    config: TrainConfig,
    data_dir: str | Path,
    out: str | Path,
    resume: bool = False,
    progress: bool = True,
) -> dict:
    """Trains `config.model` on the data set; returns the final metrics and the lowest
    validation flow error (`best_flow_mse_cm2`, best.pt's). The run folder
    `out` gets config.json, metrics.csv, val.csv (the validation flow error every
    `eval_every` iterations), loss.png and checkpoints/: last.pt every `checkpoint_every`
    iterations, and best.pt whenever a validation error is the lowest so far (a run whose
    loss spikes late keeps its best model)."""
    if config.model not in MODELS:
        raise ValueError(f"unknown model {config.model!r}; choose from {sorted(MODELS)}")
    if config.flow_balance not in FLOW_BALANCES:
        raise ValueError(
            f"flow_balance must be one of {sorted(FLOW_BALANCES)}, not {config.flow_balance!r}"
        )
    with_masks = MODELS[config.model][0] in (SE3Net, SE3PoseNet)
    if config.mask_supervision > 0 and not with_masks:
        raise ValueError(f"mask supervision needs a model with masks, not {config.model!r}")
    if config.trained not in TRAINED_PARTS:
        raise ValueError(f"trained must be one of {tuple(TRAINED_PARTS)}, not {config.trained!r}")
    if config.trained != "all" and not with_masks:
        raise ValueError(
            f"trained={config.trained!r} needs a model with masks, not {config.model!r}"
        )
    if config.local_deltas and MODELS[config.model][0] is not SE3PoseNet:
        raise ValueError(f"local deltas need an SE3-Pose-Net, not {config.model!r}")
    if not 0 <= config.anneal_iterations <= config.iterations:
        raise ValueError(
            f"anneal_iterations must be between 0 and iterations ({config.iterations}), "
            f"not {config.anneal_iterations}"
        )
    run = RunFolder(out, resume)
    out, checkpoint_path = run.path, run.last
    torch.manual_seed(config.seed)
    meta = read_meta(data_dir)
    mcfg = model_config(config, meta)
    device = resolve_device(config.device)
    checkpoint = None
    if run.resuming:  # checked before config.json is written
        _, checkpoint = load_flow_model(checkpoint_path, config.model, device)
        check_architecture(checkpoint_path, checkpoint["model_config"], mcfg)
        saved_trained = checkpoint["train_config"].get("trained", "all")
        if checkpoint["optimizer_state"] and saved_trained != config.trained:
            raise ValueError(
                f"{checkpoint_path} trained {saved_trained!r} and its optimizer state holds "
                f"those parameters alone: resume it with trained={saved_trained!r} (--trained), "
                f"or start the {config.trained!r} fine-tune from an exported copy"
            )
    run.write_config({"train": dc.asdict(config), "model": dc.asdict(mcfg), "data": str(data_dir)})
    options = dict(
        resolution=config.resolution,
        depth_noise=config.depth_noise,
        association_noise=config.association_noise,
        seed=config.seed,
    )
    train_data = FlowPairs(data_dir, "train", **options)
    val_data = FlowPairs(data_dir, "val", resolution=config.resolution)
    val = preload_pairs(val_data, config.val_pairs, config.loader_workers, "loading val", progress)
    model = make_model(config.model, mcfg).to(device)
    if TRAINED_PARTS[config.trained] is not None:
        model.requires_grad_(False)
        TRAINED_PARTS[config.trained](model).requires_grad_(True)
    trainable = [p for p in model.parameters() if p.requires_grad]
    frozen_norms = [
        m
        for m in model.modules()
        if isinstance(m, nn.BatchNorm2d) and not any(p.requires_grad for p in m.parameters())
    ]
    optimizer = torch.optim.Adam(trainable, lr=config.learning_rate) if trainable else None
    start, rng_state = 0, None
    if checkpoint is not None:
        model.load_state_dict(checkpoint["model_state"])
        if optimizer and checkpoint["optimizer_state"]:
            optimizer.load_state_dict(checkpoint["optimizer_state"])
        elif optimizer:
            warnings.warn(
                f"{checkpoint_path} has no optimizer state (an exported checkpoint): the "
                f"weights go on from iteration {checkpoint['iteration']}, Adam starts afresh",
                stacklevel=2,
            )
        start, rng_state = checkpoint["iteration"], checkpoint["torch_rng"]
        warn_schedule_change(checkpoint["model_config"], mcfg, start)
    keys = batch_keys(config)
    if config.preload:
        store = PreloadedPairs(
            train_data, keys, config.train_pairs, mcfg.input_fold, config.loader_workers, progress
        )
        size, fetch = len(store), store.batch
    else:
        size = min(config.train_pairs, len(train_data)) if config.train_pairs else len(train_data)

        def fetch(idx):
            items = [train_data[int(i)] for i in idx]
            return {k: torch.stack([it[k] for it in items]) for k in keys}

    stream = BatchStream(size, config.batch_size, config.seed)
    if rng_state is not None:  # restored last: loading data draws from the torch RNG
        torch.set_rng_state(rng_state.cpu())

    metrics = run.log("metrics.csv", METRIC_COLUMNS, "iteration", start)
    val_file = out / "val.csv"  # a resumed run that lost its val.csv starts a new one
    validation = run.log("val.csv", VALIDATION_COLUMNS, "iteration", start)
    best_path = run.best
    best_mse = lowest_validation_error(val_file) if best_path.exists() else math.inf
    sharpener = getattr(model, "sharpener", None)
    bar = tqdm(
        total=config.iterations, initial=start, disable=not progress, desc=config.model, unit="it"
    )
    clock, samples = time.perf_counter(), 0
    try:
        for iteration in range(start, config.iterations):
            model.train()
            for norm in frozen_norms:  # frozen layers keep their statistics
                norm.eval()
            batch = on_device(fetch(stream.indices(iteration)), device)
            out_dict = model(batch)
            terms = training_loss(
                out_dict,
                batch,
                config.consistency_weight,
                config.mask_supervision,
                config.flow_balance,
                mcfg.input_fold,
                config.link_flow_weight,
                config.consistency_into_deltas,
                config.relative_consistency,
                config.link_flow_centred,
            )
            lr = learning_rate_at(config, iteration)
            if optimizer:
                # set each step, so a resumed run follows this config, not the saved state
                for group in optimizer.param_groups:
                    group["lr"] = lr
                optimizer.zero_grad()
                terms["loss"].backward()
                optimizer.step()
            if sharpener is not None:
                sharpener.step()
            samples += len(batch["cloud"])
            done = iteration + 1
            if done % config.log_every == 0 or done == config.iterations:
                rate = samples / (time.perf_counter() - clock)
                clock, samples = time.perf_counter(), 0
                zero = torch.zeros(())
                metrics.write(
                    {
                        "iteration": done,
                        "loss": f"{terms['loss'].item():.6g}",
                        "flow_loss": f"{terms['flow_loss'].item():.6g}",
                        "pose_loss": f"{terms.get('pose_loss', zero).item():.6g}",
                        "gamma": sharpener.gamma if sharpener else "",
                        "sigma": sharpener.sigma if sharpener else "",
                        "samples_per_s": f"{rate:.1f}",
                        "mask_loss": f"{terms.get('mask_loss', zero).item():.6g}",
                        "learning_rate": f"{lr:.6g}",
                        "link_flow_loss": f"{terms.get('link_flow_loss', zero).item():.6g}",
                    }
                )
                bar.set_postfix(loss=f"{terms['loss'].item():.4g}")
            if done % config.eval_every == 0 or done == config.iterations:
                result = evaluate_pairs(model, val)
                validation.write(
                    {"iteration": done, **{k: f"{result[k]:.6g}" for k in VALIDATION_COLUMNS[1:]}}
                )
                if result["flow_mse_cm2"] < best_mse:
                    best_mse = result["flow_mse_cm2"]
                    save_flow_model(best_path, model, optimizer, done, config, mcfg, meta.generator)
            if done % config.checkpoint_every == 0 or done == config.iterations:
                save_flow_model(
                    checkpoint_path, model, optimizer, done, config, mcfg, meta.generator
                )
            bar.update(1)
    finally:
        bar.close()
        metrics.close()
        validation.close()
    plot_losses(out)
    return {**evaluate_pairs(model, val), "best_flow_mse_cm2": best_mse}


def plot_losses(run: Path) -> Path:
    """loss.png: training loss and validation flow RMSE against iterations."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = read_csv(run / "metrics.csv")
    val = read_csv(run / "val.csv") if (run / "val.csv").exists() else []
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.5))
    axes[0].semilogy([int(r["iteration"]) for r in rows], [float(r["loss"]) for r in rows])
    axes[0].set(xlabel="iteration", ylabel="training loss", title="loss")
    if val:
        axes[1].plot(
            [int(r["iteration"]) for r in val], [float(r["flow_rmse_cm"]) for r in val], "o-"
        )
    axes[1].set(xlabel="iteration", ylabel="flow RMSE (cm)", title="validation")
    fig.tight_layout()
    path = run / "loss.png"
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path
