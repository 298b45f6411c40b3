"""Losses and metrics of SE3-Nets and SE3-Pose-Nets (thesis 3.3.4) and the flow tables."""

from __future__ import annotations

import torch

from learned_systems.common.se3 import compose, transform_points

MOVING = 1e-3  # m: a point moves if its true flow is longer than 1 mm (thesis tables)


def normalized_3d_loss(
    flow: torch.Tensor,
    target: torch.Tensor,
    valid: torch.Tensor,
    alpha: float = 0.5,
    beta: float = 1e-3,
) -> torch.Tensor:
    """L_x = (1/N) Σ_j ‖x̂_j − x̃_j‖² / (α ‖f̃_j‖ + β) over valid points, N = moving points.

    flow, target (B, 3, H, W) m; valid (B, H, W) bool (points with depth)."""
    error = normalized_errors(flow, target, alpha, beta)
    moving = ((target.norm(dim=1) > MOVING) & valid).sum().clamp_min(1)
    return (error * valid).sum() / moving


def pair_balanced_3d_loss(
    flow: torch.Tensor,
    target: torch.Tensor,
    valid: torch.Tensor,
    floor_fraction: float = 0.01,
) -> torch.Tensor:
    """The normalized 3D loss with every pair weighing the same (ours, beyond the thesis):
    each pair's Σ_j over valid points divided by its own moving points (at least
    `floor_fraction` of its pixels, so that a still pair's spurious flow is not divided by
    ~0), then the mean over the batch. `normalized_3d_loss` divides by the whole batch's
    moving points, so a pair where only the wrist moves (a few dozen points) weighs next to
    nothing beside one where the whole arm moves.

    flow, target (B, 3, H, W) m; valid (B, H, W) bool."""
    error = (normalized_errors(flow, target) * valid).flatten(1).sum(1)
    moving = ((target.norm(dim=1) > MOVING) & valid).flatten(1).sum(1)
    floor = floor_fraction * valid[0].numel()
    return (error / moving.clamp_min(floor)).mean()


def link_relative_flow_loss(
    flow: torch.Tensor,
    target: torch.Tensor,
    valid: torch.Tensor,
    labels: torch.Tensor,
    centred: bool = False,
) -> torch.Tensor:
    """Every moving link's flow error relative to its own motion, each link of each pair
    weighing the same (ours, beyond the thesis): the mean over the (pair, link) groups
    with moving points of Σ_j ‖x̂_j − x̃_j‖² / Σ_j ‖x̃_j‖² over the group's moving points
    (1 for a model that predicts no motion; what `evaluation.link_flow_ratios` measures).
    The normalized 3D loss weighs a point by its motion, so a wrist that turns a few
    millimetres counts next to nothing beside a shoulder that moves the arm by
    centimetres; here it counts as much. `centred`: both flows less their group's mean
    first, so that what is compared is each link's motion about its own centroid (its
    turn), which the flow of a small link barely shows beside its translation.

    flow, target (B, 3, H, W) m; valid (B, H, W) bool; labels (B, H, W) int, the
    simulator's link labels (0 the background)."""
    moving = (target.norm(dim=1) > MOVING) & valid & (labels > 0)
    links = int(labels.max()) + 1
    group = (labels + links * torch.arange(len(labels), device=labels.device)[:, None, None])[
        moving
    ]
    size = links * len(labels)
    predicted, true = flow.movedim(1, -1)[moving], target.movedim(1, -1)[moving]  # (M, 3)
    if centred:
        count = torch.zeros(size, device=flow.device).index_add_(
            0, group, torch.ones_like(group, dtype=flow.dtype)
        )

        def less_mean(points: torch.Tensor) -> torch.Tensor:
            total = torch.zeros(size, 3, device=flow.device).index_add(0, group, points)
            return points - (total / count.clamp_min(1)[:, None])[group]

        predicted, true = less_mean(predicted), less_mean(true)
    error = torch.zeros(size, device=flow.device).index_add_(
        0, group, (predicted - true).pow(2).sum(1)
    )
    motion = torch.zeros(size, device=flow.device).index_add_(0, group, true.pow(2).sum(1))
    present = motion > 0
    if not present.any():
        return flow.sum() * 0.0
    return (error[present] / motion[present]).mean()


def normalized_errors(
    flow: torch.Tensor, target: torch.Tensor, alpha: float = 0.5, beta: float = 1e-3, dim: int = 1
) -> torch.Tensor:
    """Each point's ‖x̂ − x̃‖² / (α ‖f̃‖ + β) (the normalized 3D loss's terms), the xyz of
    the flows along `dim`."""
    return (flow - target).pow(2).sum(dim) / (alpha * target.norm(dim=dim) + beta)


def residual_fit_loss(
    points: torch.Tensor,
    target: torch.Tensor,
    moving: torch.Tensor,
    reference: torch.Tensor,
    candidate: torch.Tensor,
) -> torch.Tensor:
    """How badly the rigid motion `candidate` explains what `reference` leaves unexplained:
    Σ_j w_j e_j(candidate), e_j a point's normalized 3D error under a motion alone and
    w_j ∝ e_j(reference) over the moving points (no gradient through w; Σ w = 1 per
    batch element), averaged over the batch. Zero when the candidate moves every point
    the reference gets wrong exactly as it really moves.

    points, target (B, 3, N) m (the points and their true flow); moving (B, N) bool;
    reference, candidate (B, 3, 4) transforms of the points."""

    def errors(T: torch.Tensor) -> torch.Tensor:
        return normalized_errors(transform_points(T, points) - points, target)

    weights = errors(reference).detach() * moving
    weights = weights / weights.sum(1, keepdim=True).clamp_min(1e-12)
    return (weights * errors(candidate)).sum(1).mean()


RELATIVE_CONSISTENCY_FLOOR = 1e-3
"""‖Δp − I‖² below which `pose_consistency_loss(relative=True)` stops raising a still
part's weight (a 1.3° turn or a 2.2 cm step)."""


def pose_consistency_loss(
    poses, deltas, encoded_next, into_deltas: bool = False, relative: bool = False
) -> torch.Tensor:
    """L_p = ‖(p_t ⊕ Δp_t) − h_enc(x_{t+1})‖² (summed over the 3x4 entries, mean over
    parts and batch), with no gradient into Δp (thesis 3.3.4); `into_deltas`: the
    gradient reaches Δp too, so that the transition also learns the encoder's pose
    changes (the authors' code's default, which `--no-consis-delta-grads` turns off).
    `relative` (ours): each part's error divided by its own predicted motion ‖Δp − I‖²
    (no gradient; at least `RELATIVE_CONSISTENCY_FLOOR`), so that a wrist turning a few
    degrees must be followed by its pose as closely as the shoulders moving the arm."""
    predicted = compose(deltas if into_deltas else deltas.detach(), poses)
    error = (predicted - encoded_next).pow(2).sum((-1, -2))
    if relative:
        identity = torch.eye(3, 4, device=deltas.device, dtype=deltas.dtype)
        motion = (deltas.detach() - identity).pow(2).sum((-1, -2))
        error = error / motion.clamp_min(RELATIVE_CONSISTENCY_FLOOR)
    return error.mean()


def check_labels_have_masks(labels: torch.Tensor, num_masks: int) -> None:
    """Raises ValueError if a label (mask k for label k) is beyond the model's masks."""
    if int(labels.max()) >= num_masks:
        raise ValueError(f"label {int(labels.max())} has no mask: the model has {num_masks} masks")


def one_hot_masks(labels: torch.Tensor, num_masks: int) -> torch.Tensor:
    """The simulator's link labels (B, H, W) as masks (B, K, H, W): mask k is 1 on label k."""
    check_labels_have_masks(labels, num_masks)
    return torch.nn.functional.one_hot(labels, num_masks).permute(0, 3, 1, 2).float()


def mask_label_loss(masks: torch.Tensor, labels: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """Cross-entropy of the masks (B, K, H, W) against the simulator's link labels (B, H, W)
    (mask k for label k), −log m_label averaged over each label's valid pixels, then over
    the labels present, so that a small link weighs as much as the background."""
    check_labels_have_masks(labels, masks.shape[1])
    nll = -masks.gather(1, labels[:, None]).squeeze(1).clamp_min(1e-12).log()
    picked = labels[valid]
    sums = torch.zeros(masks.shape[1], device=masks.device).index_add_(0, picked, nll[valid])
    counts = torch.bincount(picked, minlength=masks.shape[1])
    present = counts > 0
    return (sums[present] / counts[present]).mean()


FLOW_BALANCES = {"points": normalized_3d_loss, "pairs": pair_balanced_3d_loss}


def training_loss(
    out: dict,
    batch: dict,
    consistency_weight: float = 10.0,
    mask_weight: float = 0.0,
    flow_balance: str = "points",
    grid_stride: int = 1,
    link_flow_weight: float = 0.0,
    consistency_into_deltas: bool = False,
    relative_consistency: bool = False,
    link_flow_centred: bool = False,
) -> dict:
    """L = L_x + 10 L_p (L_p for SE3-Pose-Nets only) + mask_weight · `mask_label_loss`
    (models with masks) + link_flow_weight · `link_relative_flow_loss` (centred with
    `link_flow_centred`; batch["labels"] needed for either weight > 0); L_x is
    `normalized_3d_loss` ("points", the thesis's) or `pair_balanced_3d_loss` ("pairs").
    `grid_stride` s: L_x and the mask loss on every s-th pixel only (a folded model's,
    `ModelConfig.input_fold`: the points its masks' grid keeps, which the centroid space
    reads, `servo.at_masks`). Returns the terms and the total."""

    def pick(image: torch.Tensor) -> torch.Tensor:
        return image if grid_stride == 1 else image[..., ::grid_stride, ::grid_stride]

    valid = pick(batch["cloud"][:, 2] > 0)
    terms = {
        "flow_loss": FLOW_BALANCES[flow_balance](pick(out["flow"]), pick(batch["flow"]), valid)
    }
    total = terms["flow_loss"]
    if "encoded_next_poses" in out:
        terms["pose_loss"] = pose_consistency_loss(
            out["poses"],
            out["transforms"],
            out["encoded_next_poses"],
            consistency_into_deltas,
            relative_consistency,
        )
        total = total + consistency_weight * terms["pose_loss"]
    if mask_weight > 0:
        terms["mask_loss"] = mask_label_loss(
            pick(out["masks"]), pick(batch["labels"]).long(), valid
        )
        total = total + mask_weight * terms["mask_loss"]
    if link_flow_weight > 0:
        terms["link_flow_loss"] = link_relative_flow_loss(
            pick(out["flow"]),
            pick(batch["flow"]),
            valid,
            pick(batch["labels"]).long(),
            link_flow_centred,
        )
        total = total + link_flow_weight * terms["link_flow_loss"]
    terms["loss"] = total
    return terms


def flow_errors(
    flow: torch.Tensor, true_flow: torch.Tensor, valid: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Per-example sums for the thesis's metric: Σ over moving points (true flow > 1 mm) of
    Σ_xyz ((pred − gt) · 100)² (cm²), and their count. MSE = sum / count; RMSE = √MSE."""
    moving = (true_flow.norm(dim=1) > MOVING) & valid
    squared = ((flow - true_flow) * 100).pow(2).sum(1)
    return (squared * moving).flatten(1).sum(1), moving.flatten(1).sum(1)
