"""Can an encoder of the SE3-Pose-Nets' kind read the joint angles from one point cloud?

A supervised probe (`networks.JointReadout`: the encoder's conv trunk and pooled FC head)
trained with the data set's true joint angles as targets, standardised per joint, and
evaluated per joint on the validation split. The servo needs the pose space to carry every
joint; if even this probe, told the answer, reads a joint no better than its spread, the
unsupervised encoder will not carry it either.
"""

from __future__ import annotations

import dataclasses as dc
import time
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from diagrams.data.format import read_meta
from learned_systems.common.checkpoints import READOUT, READOUT_VERSION, read_tagged, save_tagged
from learned_systems.common.devices import module_device, resolve_device
from learned_systems.common.run_folder import RunFolder, read_csv, read_results, write_results
from learned_systems.flow.datasets import FlowPairs
from learned_systems.flow.networks import JointReadout
from learned_systems.flow.training import BatchStream, preload_pairs

KEYS = ("cloud", "joint_angles")


@dc.dataclass
class ReadoutConfig:
    resolution: tuple[int, int] = (60, 80)
    width: int = 12
    fc_width: int = 96
    batch_size: int = 16
    learning_rate: float = 1e-3
    iterations: int = 3000
    log_every: int = 25
    eval_every: int = 500
    val_pairs: int = 1024
    """The first N validation pairs (0: all)."""
    loader_workers: int = 2
    seed: int = 0
    device: str = "auto"

    def __post_init__(self):
        if self.iterations < 1 or self.batch_size < 1:
            raise ValueError(
                f"iterations and batch_size must be at least 1, not {self.iterations} and "
                f"{self.batch_size}"
            )


@dc.dataclass
class ReadoutProbe:
    """A trained probe: the network and the standardisation of its targets (rad)."""

    model: JointReadout
    mean: torch.Tensor
    std: torch.Tensor
    joint_names: list[str]

    def joint_angles(self, clouds: torch.Tensor, batch_size: int = 128) -> torch.Tensor:
        """Joint angles (N, J) rad read from clouds (N, 3, H, W) m, on the CPU."""
        self.model.eval()
        device = module_device(self.model)
        with torch.no_grad():
            standardised = torch.cat(
                [
                    self.model(clouds[i : i + batch_size].to(device)).cpu()
                    for i in range(0, len(clouds), batch_size)
                ]
            )
        return standardised * self.std + self.mean

    def rmse_deg(self, pairs: dict) -> np.ndarray:
        """Per-joint RMSE (deg) against stacked pairs' true `joint_angles`."""
        error = self.joint_angles(pairs["cloud"]) - pairs["joint_angles"]
        return np.degrees(error.pow(2).mean(0).sqrt().numpy())

    def save(self, path: Path, config: ReadoutConfig) -> None:
        saved = {"model_state": self.model.state_dict(), "mean": self.mean, "std": self.std}
        saved.update(config=dc.asdict(config), joint_names=self.joint_names)
        save_tagged(path, READOUT, READOUT_VERSION, saved)


def load_readout(path: str | Path, device: str = "cpu") -> ReadoutProbe:
    """The probe saved by `train_joint_readout` (its run's checkpoints/last.pt);
    CheckpointError on a file of another kind or format version."""
    saved = read_tagged(path, READOUT, READOUT_VERSION, "joint-readout probe", device)
    config = saved["config"]
    model = JointReadout(config["width"], config["fc_width"], len(saved["joint_names"]))
    model.load_state_dict(saved["model_state"])
    return ReadoutProbe(model.to(device).eval(), saved["mean"], saved["std"], saved["joint_names"])


def train_joint_readout(
    config: ReadoutConfig, data_dir: str | Path, out: str | Path, progress: bool = True
) -> dict:
    """Trains the probe on a data set's training split into the run folder `out`
    (`RunFolder`: config.json, metrics.csv of the training loss, val.csv of the per-joint
    validation RMSE in deg, checkpoints/last.pt, readout.png and results.json); returns
    results.json's content: per joint the final RMSE and the validation spread (deg). A
    folder that already holds a run is refused (RunFolderError) before anything loads; a
    run of minutes is not resumed, it is run again."""
    folder = RunFolder(out)
    names = read_meta(data_dir).joint_names
    workers = config.loader_workers
    train = preload_pairs(
        FlowPairs(data_dir, "train", resolution=config.resolution),
        workers=workers, desc="loading train", progress=progress, keys=KEYS,
    )  # fmt: skip
    val = preload_pairs(
        FlowPairs(data_dir, "val", resolution=config.resolution),
        config.val_pairs, workers, "loading val", progress, KEYS,
    )  # fmt: skip
    folder.write_config({"readout": dc.asdict(config), "data": str(data_dir)})
    return fit_readout(config, train, val, names, folder.path, progress)


def fit_readout(
    config: ReadoutConfig, train: dict, val: dict, names: list[str], out: Path, progress=True
) -> dict:
    """`train_joint_readout` on stacked pairs (`cloud` (N, 3, H, W) m, `joint_angles`
    (N, J) rad) already in memory, into the run folder `out`."""
    folder = RunFolder(out)
    torch.manual_seed(config.seed)
    angles = train["joint_angles"]
    mean, std = angles.mean(0), angles.std(0).clamp(min=1e-6)
    spread = np.degrees(val["joint_angles"].std(0).numpy())
    device = resolve_device(config.device)
    model = JointReadout(config.width, config.fc_width, len(names)).to(device)
    probe = ReadoutProbe(model, mean, std, names)
    optimizer = torch.optim.Adam(model.parameters(), lr=config.learning_rate)
    stream = BatchStream(len(angles), config.batch_size, config.seed)
    columns = [f"{n}_rmse_deg" for n in names]
    metrics = folder.log("metrics.csv", ["iteration", "loss"], "iteration", 0)
    validation = folder.log("val.csv", ["iteration", *columns], "iteration", 0)
    start = time.perf_counter()
    bar = tqdm(total=config.iterations, disable=not progress, desc="readout", unit="it")
    try:
        for iteration in range(config.iterations):
            model.train()
            idx = stream.indices(iteration)
            target = ((angles[idx] - mean) / std).to(device)
            loss = (model(train["cloud"][idx].to(device)) - target).pow(2).mean()
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            done = iteration + 1
            if done % config.log_every == 0 or done == config.iterations:
                metrics.write({"iteration": done, "loss": f"{loss.item():.6g}"})
                bar.set_postfix(loss=f"{loss.item():.3g}")
            if done % config.eval_every == 0 or done == config.iterations:
                rmse = probe.rmse_deg(val)
                validation.write({"iteration": done} | {c: f"{r:.4g}" for c, r in zip(
                    columns, rmse, strict=True)})  # fmt: skip
            bar.update(1)
    finally:
        bar.close()
        metrics.close()
        validation.close()
    seconds = time.perf_counter() - start
    folder.last.parent.mkdir(exist_ok=True)
    probe.save(folder.last, config)
    result = {
        "rmse_deg": dict(zip(names, map(float, rmse), strict=True)),
        "spread_deg": dict(zip(names, map(float, spread), strict=True)),
        "train_seconds": seconds,
    }
    write_results(folder.path, result)
    plot_readout(folder.path)
    return result


def plot_readout(run: Path) -> Path:
    """readout.png: each joint's validation RMSE against iterations, its spread dashed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = read_csv(run / "val.csv")
    spread = read_results(run)["spread_deg"]
    fig, ax = plt.subplots(figsize=(7, 4))
    steps = [int(r["iteration"]) for r in rows]
    for i, (name, value) in enumerate(spread.items()):
        color = f"C{i}"
        ax.plot(steps, [float(r[f"{name}_rmse_deg"]) for r in rows], "o-", color=color, label=name)
        ax.axhline(value, color=color, linestyle="--", linewidth=0.8)
    ax.set(xlabel="iteration", ylabel="validation RMSE (deg)",
           title="joint readout (dashed: the validation spread)")  # fmt: skip
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    path = run / "readout.png"
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path
