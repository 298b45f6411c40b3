"""Evaluation of flow models: the thesis's flow tables, multi-step rollouts, pose
consistency and mask images."""

from __future__ import annotations

import numpy as np
import torch

from diagrams.data.format import depth_from_storage
from diagrams.sim.ground_truth import rigid_flow
from diagrams.sim.sensors import depth_to_organized_cloud
from learned_systems.common.devices import module_device, on_device
from learned_systems.common.se3 import blend_transforms, compose, inverse, matrix_to_axis_angle
from learned_systems.flow.datasets import ASSOCIATION_NOISE, FlowPairs
from learned_systems.flow.losses import MOVING, flow_errors
from learned_systems.flow.training import evaluate_pairs, flow_metrics, preload_pairs

THESIS = {
    # data set kind -> [(row label, {model: value})]: thesis Table 2.1 (flow MSE) and, for
    # the Baxter, Table 3.1 (flow RMSE, cm, simulated)
    "baxter": [
        (
            "thesis Table 2.1 MSE (Baxter)",
            {
                "se3net": 0.074,
                "se3net_large": 0.057,
                "nopenalty": 0.074,
                "flow": 0.11,
                "flow_large": 0.063,
                "nomotion": 0.33,
            },
        ),
        (
            "thesis Table 3.1 RMSE (simulated)",
            {
                "se3posenet": 0.027,
                "se3posenet_ja": 0.017,
                "se3net": 0.022,
                "se3net_ja": 0.012,
                "flow": 0.037,
                "flow_ja": 0.021,
            },
        ),
    ],
    "boxes_single": [
        (
            "thesis Table 2.1 MSE (single box)",
            {
                "se3net": 3.73,
                "se3net_large": 1.65,
                "nopenalty": 4.39,
                "flow": 10.1,
                "flow_large": 2.48,
                "nomotion": 23.24,
            },
        ),
    ],
    "boxes_multiple": [
        (
            "thesis Table 2.1 MSE (multiple boxes)",
            {
                "se3net": 3.22,
                "se3net_large": 1.29,
                "nopenalty": 2.83,
                "flow": 6.2,
                "flow_large": 1.69,
                "nomotion": 21.84,
            },
        ),
    ],
}
NAMES = {
    "se3posenet": "SE3-Pose-Nets",
    "se3posenet_ja": "SE3-Pose-Nets +JA",
    "se3net": "SE3-Nets",
    "se3net_ja": "SE3-Nets +JA",
    "se3net_large": "SE3-Nets (Large)",
    "nopenalty": "No-Penalty",
    "flow": "Flow",
    "flow_ja": "Flow +JA",
    "flow_large": "Flow (Large)",
    "nomotion": "No-Motion",
    **{f"targets_{noise}": f"Targets ({noise})" for noise in ASSOCIATION_NOISE},
}


def model_name(key: str) -> str:
    """The model of a key: "se3posenet", or "se3posenet@RUN" (two checkpoints of one
    model, named by their runs) -> "se3posenet"."""
    return key.partition("@")[0]


def model_label(key: str) -> str:
    """The display name of a model key: "se3posenet" -> "SE3-Pose-Nets",
    "se3posenet@RUN" -> "SE3-Pose-Nets (RUN)"."""
    name, run = model_name(key), key.partition("@")[2]
    return NAMES.get(name, name) + (f" ({run})" if run else "")


def flow_table(
    models: dict,
    data_dir,
    resolution,
    split: str = "test",
    pairs: int = 0,
    depth_noise: str | None = None,
    association_noise: str | None = None,
) -> dict:
    """{model name: metrics} on the split (every pair, or the first `pairs`); with
    `depth_noise` (`DEPTH_NOISE`) the models see noisy clouds, as a depth sensor gives
    them, and are scored against the true flow (thesis Table 2.2). With
    `association_noise` (`ASSOCIATION_NOISE`, Table 2.3) the table also scores, as
    "targets_NOISE", the flow targets that noise makes of the same pairs against the true
    flow: what a model that fitted those training targets exactly would score (the
    models' inputs and scores are the same either way)."""
    data = preload_pairs(
        FlowPairs(
            data_dir,
            split,
            resolution=resolution,
            depth_noise=depth_noise,
            association_noise=association_noise,
        ),
        pairs,
        desc=f"loading {split}",
    )
    results = {name: evaluate_pairs(model, data) for name, model in models.items()}
    if association_noise is not None:
        sums, counts = flow_errors(data["flow"], data["true_flow"], data["cloud"][:, 2] > 0)
        results[f"targets_{association_noise}"] = flow_metrics(float(sums.sum()), int(counts.sum()))
    return results


def markdown_table(results: dict, timing: dict | None = None, kind: str = "baxter") -> str:
    """Layout of thesis Tables 2.1/3.1: models side by side, ours beside the thesis's
    numbers for the same kind of data set."""
    names = list(results)

    def row(label: str, cell) -> str:
        return f"| {label} | " + " | ".join(cell(n) for n in names) + " |"

    rows = [
        "| | " + " | ".join(model_label(n) for n in names) + " |",
        "|---" * (len(names) + 1) + "|",
        row("flow MSE (cm², ours)", lambda n: f"{results[n]['flow_mse_cm2']:.4f}"),
        row("flow RMSE (cm, ours)", lambda n: f"{results[n]['flow_rmse_cm']:.4f}"),
    ]
    for label, values in THESIS.get(kind, []):
        rows.append(row(label, lambda n, values=values: str(values.get(model_name(n), "–"))))
    if timing:
        rows.append(
            row(
                "training time (min)",
                lambda n: f"{timing[n]['train_seconds'] / 60:.1f}" if n in timing else "–",
            )
        )
        rows.append(
            row(
                "training samples/s",
                lambda n: f"{timing[n]['samples_per_s']:.0f}" if n in timing else "–",
            )
        )
    return "\n".join(rows)


def predict(model, batch: dict) -> dict:
    """model(batch) with the batch on the model's device, its tensors back on the CPU."""
    with torch.no_grad():
        out = model(on_device(batch, module_device(model)))
    return {k: v.cpu() if torch.is_tensor(v) else v for k, v in out.items()}


def rollout_errors(model, data: FlowPairs, horizon: int, starts: int = 32, seed: int = 0) -> dict:
    """Multi-step prediction error (flow RMSE of the accumulated motion, cm) for steps
    1..horizon, feeding predictions back; for SE3-Pose-Nets also rolled out in pose space
    (poses iterated by the transition, masks of the first frame). Returns {mode: (horizon,)}."""
    meta, k, s = data.meta, data.k, data.stride
    rng = np.random.default_rng(seed)
    usable = [i for i, q in enumerate(data.sequences) if q.frames > horizon * k]
    if not usable:
        raise ValueError(f"no sequence is longer than {horizon * k} frames")
    sums = {"cloud": np.zeros(horizon), "pose": np.zeros(horizon)}
    counts = np.zeros(horizon)
    pose_space = hasattr(model, "transition")
    device = module_device(model)
    model.eval()
    for _ in range(starts):
        i = int(rng.choice(usable))
        shard = data.shard(i)
        t0 = int(rng.integers(0, data.sequences[i].frames - horizon * k))
        depth = depth_from_storage(shard["depth"][t0])
        cloud0 = depth_to_organized_cloud(depth, data.full_info)[:, ::s, ::s]
        bodies = shard["bodies"][t0, ::s, ::s].astype(np.int64)
        x0 = torch.from_numpy(np.ascontiguousarray(cloud0))[None].to(device)
        cloud, valid = x0.clone(), x0[:, 2] > 0
        with torch.no_grad():
            if pose_space:
                angles = torch.from_numpy(shard["joint_positions"][t0]).float()[None]
                poses, masks = model.encoder(x0, angles.to(device))
                poses0 = poses
            for step in range(1, horizon + 1):
                t = t0 + (step - 1) * k
                control = (
                    shard["commands"][t : t + k].mean(0)
                    if meta.kind == "baxter"
                    else shard["commands"][t]
                )
                batch = {
                    "cloud": cloud,
                    "control": torch.from_numpy(control).float()[None].to(device),
                    "joint_angles": torch.from_numpy(shard["joint_positions"][t])
                    .float()[None]
                    .to(device),
                }
                cloud = cloud + model(batch)["flow"]
                truth = rigid_flow(cloud0, bodies, shard["X_CB"][t0], shard["X_CB"][t0 + step * k])
                truth = torch.from_numpy(truth)[None].to(device)
                moving = (truth.norm(dim=1) > MOVING) & valid
                counts[step - 1] += int(moving.sum())
                sums["cloud"][step - 1] += float(
                    (((cloud - x0) - truth) * 100).pow(2).sum(1)[moving].sum()
                )
                if pose_space:
                    poses = compose(model.transition(poses, batch["control"]), poses)
                    motion = compose(poses, inverse(poses0))
                    predicted = blend_transforms(x0, masks, motion) - x0
                    sums["pose"][step - 1] += float(
                        ((predicted - truth) * 100).pow(2).sum(1)[moving].sum()
                    )
    result = {"cloud": np.sqrt(sums["cloud"] / np.maximum(counts, 1))}
    if pose_space:
        result["pose"] = np.sqrt(sums["pose"] / np.maximum(counts, 1))
    return result


def pose_consistency(
    model, data: FlowPairs, pairs: int = 400, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """(joint error (rad, norm over the 7 joints), pose error (Frobenius, summed over parts))
    between random frame pairs of the same sequence (thesis Fig. 3.7)."""
    rng = np.random.default_rng(seed)
    s = data.stride
    joint_errors, pose_errors = [], []
    device = module_device(model)
    model.eval()
    with torch.no_grad():
        for _ in range(pairs):
            i = int(rng.integers(len(data.sequences)))
            shard = data.shard(i)
            a, b = rng.integers(0, data.sequences[i].frames, 2)
            clouds = [
                depth_to_organized_cloud(depth_from_storage(shard["depth"][f]), data.full_info)[
                    :, ::s, ::s
                ]
                for f in (a, b)
            ]
            x = torch.from_numpy(np.ascontiguousarray(np.stack(clouds)))
            q = torch.from_numpy(shard["joint_positions"][[a, b]]).float()
            poses, _ = model.encoder(x.to(device), q.to(device))
            joint_errors.append(
                float(np.linalg.norm(shard["joint_positions"][a] - shard["joint_positions"][b]))
            )
            pose_errors.append(float((poses[0] - poses[1]).pow(2).sum().sqrt()))
    return np.array(joint_errors), np.array(pose_errors)


def random_picks(data, examples: int, seed: int) -> np.ndarray:
    """`examples` distinct random item indices of `data` (all of them if it holds fewer)."""
    rng = np.random.default_rng(seed)
    return rng.choice(len(data), size=min(examples, len(data)), replace=False)


def mask_link_shares(model, data: FlowPairs, examples: int = 200, seed: int = 0) -> np.ndarray:
    """(L, K): the share of true link l's pixels (l = 0: background) whose arg-max mask is
    k, over `examples` random items; rows of links never seen are zeros. A model that has
    segmented the arm puts each moving link's row on a mask of its own."""
    picks = random_picks(data, examples, seed)
    counts = None
    model.eval()
    for i in picks:
        item = data[int(i)]
        masks = predict(model, {k: v[None] for k, v in item.items()})["masks"][0]
        if counts is None:
            counts = np.zeros((len(data.meta.label_names), masks.shape[0]))
        valid = item["cloud"][2] > 0
        np.add.at(counts, (item["labels"][valid].numpy(), masks.argmax(0)[valid].numpy()), 1)
    totals = counts.sum(1, keepdims=True)
    return np.divide(counts, totals, out=np.zeros_like(counts), where=totals > 0)


def link_flow_ratios(
    model,
    data: FlowPairs,
    examples: int = 600,
    seed: int = 0,
    only_joints: list[int] | None = None,
    batch_size: int = 32,
) -> tuple[np.ndarray, int]:
    """((L,) per true link label: the model's squared flow error over that link's moving
    points divided by No-Motion's (the squared true flow), NaN where no point moved; the
    number of pairs used). Over `examples` random pairs, or with `only_joints` (indices
    of the data's joints) over those among them in which those joints move (> 0.01 rad
    between the frames) and no other does (< 0.002 rad): what share of each link's motion
    the model explains when only, say, the wrist moves."""
    picks = random_picks(data, examples, seed)
    labels = len(data.meta.label_names)
    error, still, used = np.zeros(labels), np.zeros(labels), 0
    model.eval()
    for start in range(0, len(picks), batch_size):
        items = [data[int(i)] for i in picks[start : start + batch_size]]
        batch = {k: torch.stack([item[k] for item in items]) for k in items[0]}
        if only_joints is not None:
            moved = (batch["next_joint_angles"] - batch["joint_angles"]).abs()
            others = np.setdiff1d(np.arange(moved.shape[1]), only_joints)
            keep = (moved[:, only_joints].max(1).values > 0.01) & (
                moved[:, others].max(1).values < 0.002
            )
            batch = {k: v[keep] for k, v in batch.items()}
        if len(batch["cloud"]) == 0:
            continue
        used += len(batch["cloud"])
        flow = predict(model, batch)["flow"]
        truth = batch["true_flow"]
        moving = (truth.norm(dim=1) > MOVING) & (batch["cloud"][:, 2] > 0)
        link = batch["labels"].long()[moving].numpy()
        np.add.at(error, link, (flow - truth).pow(2).sum(1)[moving].numpy())
        np.add.at(still, link, truth.pow(2).sum(1)[moving].numpy())
    return np.divide(error, still, out=np.full(labels, np.nan), where=still > 0), used


def pose_geometry(model, data: FlowPairs, examples: int = 3000, seed: int = 0) -> dict:
    """Where an SE3-Pose-Net's poses sit and how much of each link's turn its deltas hold,
    over `examples` random pairs, each link read through its dominant mask
    (`mask_link_shares`):

    * center_offset_m (L,): the median distance between a link's pose translation and
      the centroid of the link's points (camera frame, m; NaN for unseen links);
    * rotation_recovered (J, L): over the pairs in which only joint j turns (> 0.02 rad
      between the frames; every other < 0.002), the median of the rotation angle of the
      transition's delta for link l over |Δq_j|, for the links that joint turns. A revolute
      joint turns every link after it by exactly its own angle (label l is the link after
      joint l − 1), so 1 is right and 0 is a delta that moves the link without turning
      it; NaN where joint j does not turn link l or no such pair was drawn;
    * visible_motion (J,): over the same pairs, the median of Σ‖true flow‖ over the
      image per rad of the joint's turn (m/rad): how much of the joint's motion the
      camera sees at this resolution;
    * pairs (J,): the single-joint pairs behind each row."""
    shares = mask_link_shares(model, data, 200, seed)
    mask_of = shares.argmax(1)
    labels, joints = shares.shape[0], len(data.meta.joint_names)
    offsets = [[] for _ in range(labels)]
    turns = [[[] for _ in range(labels)] for _ in range(joints)]
    visible = [[] for _ in range(joints)]
    model.eval()
    for i in random_picks(data, examples, seed):
        item = data[int(i)]
        moved = (item["next_joint_angles"] - item["joint_angles"]).abs()
        single = (moved > 0.02).nonzero().flatten().tolist()
        single = single[0] if len(single) == 1 and (moved < 0.002).sum() == joints - 1 else None
        if single is None and len(offsets[1]) >= 40:
            continue
        out = predict(model, {k: v[None] for k, v in item.items()})
        if len(offsets[1]) < 40:
            for link in range(1, labels):
                points = item["cloud"][:, item["labels"] == link]
                if points.shape[1] >= 3:
                    center = out["poses"][0, mask_of[link], :, 3]
                    offsets[link].append(float((center - points.mean(1)).norm()))
        if single is not None:
            visible[single].append(float(item["true_flow"].norm(dim=0).sum() / moved[single]))
            angles = matrix_to_axis_angle(out["transforms"][0, :, :, :3]).norm(dim=-1)
            angles = angles / moved[single]
            for link in range(single + 1, labels):
                turns[single][link].append(float(angles[mask_of[link]]))

    def median(values):
        return float(np.median(values)) if values else float("nan")

    return {
        "center_offset_m": np.array([median(v) for v in offsets]),
        "rotation_recovered": np.array([[median(v) for v in row] for row in turns]),
        "visible_motion": np.array([median(v) for v in visible]),
        "pairs": np.array([len(row[-1]) for row in turns]),
    }


def moving_parts(shares: np.ndarray) -> int:
    """How many masks the moving links (rows 1.. of `mask_link_shares`) are split among,
    each link counted at its dominant mask: 7 for a Baxter arm segmented into its links,
    1 when one mask takes the whole arm."""
    seen = shares[1:].sum(1) > 0
    return len(set(shares[1:].argmax(1)[seen].tolist()))


def mask_grid(model, data: FlowPairs, path, examples: int = 6, seed: int = 0):
    """PNG grid: depth, true link labels and the arg-max of the predicted masks."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    picks = random_picks(data, examples, seed)
    fig, axes = plt.subplots(3, len(picks), figsize=(2.2 * len(picks), 5.4), squeeze=False)
    model.eval()
    for column, i in enumerate(picks):
        item = data[int(i)]
        masks = predict(model, {k: v[None] for k, v in item.items()})["masks"][0]
        axes[0, column].imshow(item["cloud"][2].numpy(), cmap="viridis")
        axes[1, column].imshow(
            item["labels"].numpy(), cmap="tab10", vmin=0, vmax=9, interpolation="nearest"
        )
        axes[2, column].imshow(
            masks.argmax(0).numpy(), cmap="tab10", vmin=0, vmax=9, interpolation="nearest"
        )
        for row in range(3):
            axes[row, column].set_xticks([])
            axes[row, column].set_yticks([])
    for row, label in enumerate(["depth", "true links", "predicted masks"]):
        axes[row, 0].set_ylabel(label)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path
