"""Reactive visuomotor control by gradient descent through a learned model (thesis 3.4).

Both of the thesis's controllers minimise the squared error between what a model predicts
for a control u and a target, E(u) = ‖f(u) − y_T‖², one step ahead, from u = 0:

- Algorithm 2 (SE3-Pose-Nets, pose space): f(u) = p_t ⊕ h_trans(p_t, u), the predicted
  next poses (K·12 numbers), y_T = h_enc(x_T), the encoded target cloud. No data
  association is needed.
- Centroids (ours, beyond the thesis; SE3-Pose-Nets): f(u) = the centroid of the cloud's
  points under each of the encoder's K masks after the transform layer has moved them by
  the transition's deltas h_trans(p_t, u), y_T = the centroids of the target cloud under
  its own masks. No data association either (masks correspond by index, as poses do); the
  centroids of a link's hundreds of points move with every joint that moves the link,
  where the encoder's poses barely follow the wrist.
- Algorithm 1 (SE3-Nets, observation space): f(u) = the predicted next cloud, y_T = where
  each current point is in the target scene: this needs data association between the
  current and the target clouds.

The direction g is the gradient dE/du (method "bp", by backprop) or the Gauss-Newton step
(JᵀJ + λI)⁻¹ Jᵀ r with r = f(0) − y_T and J = ∂f/∂u by batched forward differences
(method "gn": one batch of U + 1 predictions). With the speed rule "decay" (the thesis's)
the command is u = −s · g/‖g‖ with the speed s = u_max while the error is large, decaying
linearly once ‖r‖ falls below `decay_fraction` times the task's initial ‖r‖ (the authors'
slow-down near convergence, so the arm settles instead of chattering at u_max). With
"step" (Gauss-Newton only) the command is the step itself, u = −g, shortened to u_max when
longer: the control that, by the model's linearisation, reaches the target in one
prediction horizon. Its length follows the remaining error joint by joint, where "decay"
slows every joint once the largest share of ‖r‖ (the shoulders') is gone.

Pure torch, no Drake: `learned_systems.visuomotor.systems` wraps it as LeafSystems.
"""

from __future__ import annotations

import dataclasses as dc
from collections.abc import Callable

import numpy as np
import torch

from learned_systems.common.se3 import compose

Predictor = Callable[[torch.Tensor], torch.Tensor]
"""controls (N, U) -> flattened predictions (N, D) for one current observation."""

METHODS = ("gn", "bp")
SPEED_RULES = ("decay", "step")
SPACES = ("poses", "centroids")
MIN_MASK_WEIGHT = 1e-3
"""Points' worth of mask weight below which a centroid's denominator is held (an empty
mask's centroid is then about the origin, in the current and the target cloud alike)."""


@dc.dataclass
class ServoConfig:
    """The controller's settings; defaults are the thesis's (3.4) and the authors' code."""

    method: str = "gn"
    """'gn' (Gauss-Newton, finite-difference Jacobian) or 'bp' (gradient by backprop)."""
    space: str = "poses"
    """What a learned pose-space controller drives to its target: 'poses' (Algorithm 2) or
    'centroids' (each mask's centroid of the cloud; `centroid_predictor`)."""
    max_speed: float = 1.0
    """u_max, rad/s: the norm of the commanded joint-velocity vector."""
    damping: float = 1e-4
    """λ of the Gauss-Newton step."""
    fd_step: float = 1e-3
    """ε of the forward differences, in control units (rad/s)."""
    speed: str = "decay"
    """'decay' (the thesis's: u_max along the direction, decaying below `decay_fraction`)
    or 'step' (the Gauss-Newton step's own length, at most u_max; method 'gn' only)."""
    decay_fraction: float = 0.25
    """Below this fraction of the initial residual norm the speed decays linearly to 0."""
    period: float = 1 / 30
    """Control period, s (the thesis's 30 Hz)."""
    controlled_joints: int = 0
    """Command only the first N controls and hold the others at 0 (the thesis's benchmark
    controls six of the Baxter's seven joints); 0: all."""

    def validate(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, not {self.method!r}")
        if self.space not in SPACES:
            raise ValueError(f"space must be one of {SPACES}, not {self.space!r}")
        if self.speed not in SPEED_RULES:
            raise ValueError(f"speed must be one of {SPEED_RULES}, not {self.speed!r}")
        if self.speed == "step" and self.method != "gn":
            raise ValueError("speed 'step' needs method 'gn' (a backprop gradient has no length)")
        if self.controlled_joints < 0:
            raise ValueError(f"controlled_joints must be >= 0, not {self.controlled_joints}")
        for name in ("max_speed", "damping", "fd_step", "decay_fraction", "period"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, not {getattr(self, name)!r}")


def finite_difference_jacobian(
    predict: Predictor, num_controls: int, step: float, like: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """(f(0) (D,), J (D, U)) from one batch of U + 1 predictions at u = 0 and u = ε e_i."""
    controls = torch.cat(
        [
            torch.zeros(1, num_controls, dtype=like.dtype, device=like.device),
            step * torch.eye(num_controls, dtype=like.dtype, device=like.device),
        ]
    )
    with torch.no_grad():
        predictions = predict(controls)
    return predictions[0], ((predictions[1:] - predictions[0]) / step).T


def gauss_newton_direction(
    predict: Predictor, target: torch.Tensor, num_controls: int, config: ServoConfig
) -> tuple[torch.Tensor, torch.Tensor]:
    """(g = (JᵀJ + λI)⁻¹ Jᵀ r, r): −g is the damped least-squares step towards the target."""
    prediction, J = finite_difference_jacobian(predict, num_controls, config.fd_step, target)
    r = prediction - target
    eye = torch.eye(num_controls, dtype=J.dtype, device=J.device)
    g = torch.linalg.solve(J.T @ J + config.damping * eye, J.T @ r)
    return g, r


def backprop_direction(
    predict: Predictor, target: torch.Tensor, num_controls: int, fd_step: float
) -> tuple[torch.Tensor, torch.Tensor]:
    """(g = dE/du at u = 0, r) with E = ‖f(u) − y_T‖², by autograd; for a predictor that
    autograd cannot follow (the oracle's kinematics) the same gradient 2 Jᵀ r, with J by
    finite differences of step `fd_step`."""
    u = torch.zeros(1, num_controls, dtype=target.dtype, device=target.device)
    u.requires_grad_(True)
    with torch.enable_grad():
        r = predict(u)[0] - target
        if r.requires_grad:
            (g,) = torch.autograd.grad((r * r).sum(), u)
            return g[0], r.detach()
    _, J = finite_difference_jacobian(predict, num_controls, fd_step, target)
    return 2 * J.T @ r, r


def servo_command(
    predict: Predictor,
    target: torch.Tensor,
    num_controls: int,
    config: ServoConfig,
    initial_residual_norm: float | None = None,
) -> tuple[np.ndarray, float]:
    """(u (U,) float64 rad/s, ‖r‖) for one control step; u = 0 if any number is not finite.

    `initial_residual_norm` is ‖r‖ at the task's first step (sets the decay); None means
    this is the first step. With `config.controlled_joints` = N > 0 the direction is
    sought over the first N controls only, the others held at 0."""
    active = min(config.controlled_joints or num_controls, num_controls)
    if active < num_controls:
        every = predict

        def predict(controls: torch.Tensor) -> torch.Tensor:
            return every(torch.nn.functional.pad(controls, (0, num_controls - active)))

    if config.method == "gn":
        g, r = gauss_newton_direction(predict, target, active, config)
    else:
        g, r = backprop_direction(predict, target, active, config.fd_step)
    u = np.zeros(num_controls)
    error = float(torch.linalg.vector_norm(r))
    norm = float(torch.linalg.vector_norm(g))
    if not (np.isfinite(error) and np.isfinite(norm)) or norm == 0.0:
        return u, error
    if config.speed == "step":
        speed = min(norm, config.max_speed)
    else:
        reference = error if initial_residual_norm is None else initial_residual_norm
        speed = config.max_speed * min(1.0, error / max(config.decay_fraction * reference, 1e-12))
    u[:active] = (-speed / norm) * g.detach().double().cpu().numpy()
    return u, error


def shifted(predict: Predictor, applied: torch.Tensor, seconds: float, horizon: float) -> Predictor:
    """f acting on a frame `seconds` old, while the controls `applied` (U,) have moved the
    arm since: f'(u) = f(u + applied · seconds / horizon), for a predictor of the change a
    constant control makes over `horizon` s. (Moving at `applied` for `seconds`, then at u
    for `horizon`, ends where the constant control u + applied · seconds / horizon would,
    to first order.) With `applied` = 0 or `seconds` = 0, f itself."""
    if seconds == 0 or not torch.any(applied):
        return predict
    offset = applied * (seconds / horizon)
    return lambda controls: predict(controls + offset)


def linear_predictor(J: torch.Tensor, offset: torch.Tensor) -> Predictor:
    """f(u) = offset + J u: J (D, U), offset (D,)."""
    return lambda controls: controls @ J.T + offset


def pose_predictor(transition: torch.nn.Module, poses: torch.Tensor) -> Predictor:
    """Algorithm 2's f(u) = p ⊕ h_trans(p, u) = Δp ∘ p for one pose set p (K, 3, 4),
    flattened to (N, 12K)."""

    def predict(controls: torch.Tensor) -> torch.Tensor:
        p = poses.expand(len(controls), *poses.shape)
        return compose(transition(p, controls), p).flatten(1)

    return predict


def at_masks(cloud: torch.Tensor, masks: torch.Tensor) -> torch.Tensor:
    """The cloud (..., 3, H, W) at its masks' (..., K, h, w) resolution: itself, or, for
    masks decoded at a stride s (`ModelConfig.mask_grid_stride`; h = ceil(H / s)), every s-th
    point. Not the masks upsampled: a 2×2 block's mask at an edge of the arm would weigh
    the background points behind it, a metre away, into the arm's centroids (the cloud's
    own subsampling, `systems.subsample`, keeps one real point per block)."""
    (big_h, big_w), (h, w) = cloud.shape[-2:], masks.shape[-2:]
    stride = -(-big_h // h)
    if (h, w) != (-(-big_h // stride), -(-big_w // stride)):
        raise ValueError(f"masks {(h, w)} are not the cloud {(big_h, big_w)} at a stride")
    return cloud if stride == 1 else cloud[..., ::stride, ::stride]


def mask_centroids(
    cloud: torch.Tensor, masks: torch.Tensor, valid: torch.Tensor | None = None
) -> torch.Tensor:
    """(B, K, 3) m: the centroid of each mask's points of clouds (B, 3, H, W) m, camera
    frame, weighted by the masks (B, K, h, w), at their resolution (`at_masks`), and
    counting only `valid` points ((B, 1, h, w) or broadcastable; default: those with depth
    z > 0)."""
    cloud = at_masks(cloud, masks)
    weights, total = _centroid_weights(cloud[:, 2:3] > 0 if valid is None else valid, masks)
    return torch.einsum("bkhw,bihw->bki", weights, cloud) / total[..., None]


def centroid_features(cloud: torch.Tensor, masks: torch.Tensor) -> torch.Tensor:
    """The centroid space's features of one cloud (3, h, w) m and its masks (K, h, w),
    flattened (4K,): each mask's centroid of the valid points (3K, m, `mask_centroids`),
    then each mask's weight over them (K, in points, `visibility_weighted` compares it)."""
    centroids = mask_centroids(cloud[None], masks[None])[0]
    return torch.cat([centroids.flatten(), mask_weights(cloud, masks)])


def mask_weights(cloud: torch.Tensor, masks: torch.Tensor) -> torch.Tensor:
    """(K,) each mask's (K, h, w) weight over the valid points of one cloud (3, h, w): how
    much of its part the cloud shows, in points (at the masks' resolution, `at_masks`)."""
    return _centroid_weights(at_masks(cloud, masks)[2:3] > 0, masks)[1]


def visibility_weighted(
    predict: Predictor, weights: torch.Tensor, target: torch.Tensor
) -> tuple[Predictor, torch.Tensor]:
    """(f', the target's centroids) for the centroid space's target features `target` (4K,
    `centroid_features`): f'(u) = c_T + s ⊙ (f(u) − c_T) draws each of the K centroids of
    `predict` (N, 3K) towards its target by s_k = min(n_k, n_k^T) / max(n_k, n_k^T), from
    its mask's weight now (`weights`, K) and at the target. A part that the cloud shows
    much less or more of than at the target (hidden behind an object, or out of view) has a
    centroid that moved with what is visible, which the transform layer does not model, so
    its error counts less."""
    k = len(weights)
    if target.shape != (4 * k,):
        raise ValueError(f"the target must hold {4 * k} centroid features, not {target.shape}")
    goal, seen = target[: 3 * k], target[3 * k :]
    share = (torch.minimum(weights, seen) / torch.maximum(weights, seen)).repeat_interleave(3)

    def weighted(controls: torch.Tensor) -> torch.Tensor:
        return goal + share * (predict(controls) - goal)

    return weighted, goal


def _centroid_weights(valid: torch.Tensor, masks: torch.Tensor):
    """(each point's weight in each mask's centroid, each mask's total weight, held at
    MIN_MASK_WEIGHT or more)."""
    weights = masks * valid
    return weights, weights.sum((-2, -1)).clamp(min=MIN_MASK_WEIGHT)


def centroid_predictor(
    transition: torch.nn.Module, poses: torch.Tensor, cloud: torch.Tensor, masks: torch.Tensor
) -> Predictor:
    """The centroid space's f(u): the `mask_centroids` of one cloud (3, h, w) after the
    transform layer has moved its points by the deltas h_trans(p, u) of poses p (K, 3, 4),
    each point keeping its masks (K, h, w) and its validity, flattened to (N, 3K); masks
    coarser than the cloud see it at their resolution (`at_masks`).

    Computed without moving the points: with w_kj = m_kj·valid_j, the moved centroid k is
    Σ_i (R_i A_ki + t_i B_ki) / Σ_j w_kj for A_ki = Σ_j w_kj m_ij x_j and B_ki = Σ_j w_kj m_ij,
    both summed once per frame (K·K numbers, not N blended clouds), as two matrix products
    (a three-operand einsum without opt_einsum took 5× as long at 120×160)."""
    cloud = at_masks(cloud, masks)
    weights, total = _centroid_weights(cloud[2] > 0, masks)
    k = len(masks)
    weights, flat_masks = weights.reshape(k, -1), masks.reshape(k, -1)
    shares = weights @ flat_masks.T
    masked_points = (flat_masks[:, None] * cloud.reshape(1, 3, -1)).reshape(3 * k, -1)
    moments = (weights @ masked_points.T).reshape(k, k, 3)

    def predict(controls: torch.Tensor) -> torch.Tensor:
        deltas = transition(poses.expand(len(controls), *poses.shape), controls)
        moved = torch.einsum("nicd,kid->nkc", deltas[..., :3], moments) + torch.einsum(
            "nic,ki->nkc", deltas[..., 3], shares
        )
        return (moved / total[:, None]).flatten(1)

    return predict


def cloud_predictor(se3net: torch.nn.Module, cloud: torch.Tensor, valid: torch.Tensor) -> Predictor:
    """Algorithm 1's f(u) = the SE3-Net's predicted next cloud (x + flow) at the `valid`
    pixels of one cloud (3, h, w), flattened to (N, 3·n_valid). The cloud is encoded once
    (its conv features do not depend on u); each batch of controls runs the decoder and
    the SE(3) head (`SE3Net.motion`)."""
    cloud = cloud[None]
    with torch.no_grad():
        features = se3net.encoder(cloud)

    def predict(controls: torch.Tensor) -> torch.Tensor:
        moved = cloud + se3net.motion(cloud, features, controls)["flow"]
        return moved[:, :, valid].flatten(1)

    return predict
