"""SE3-Nets, SE3-Pose-Nets and flow baselines (thesis ch. 2 and 3) as plain nn.Modules.

Every model maps a batch (dict of tensors, see `learned_systems.flow.datasets`) to a dict with
at least `flow` (B, 3, H, W), the predicted 3D motion of each input point (m, camera
frame); SE(3) models also return `masks` (B, K, H, W) and `transforms` (B, K, 3, 4), and
SE3-Pose-Nets `poses` and `next_poses`. Sizes are configurable (ModelConfig); the
defaults are the thesis's (K = 8, axis-angle, identity-initialised SE(3) heads, weight
sharpening on, PReLU and BatchNorm).
"""

from __future__ import annotations

import copy
import dataclasses as dc

import torch
import torch.nn.functional as F
from torch import nn
from torch.nn.utils.fusion import fuse_conv_bn_eval

from learned_systems.common.se3 import (
    PARAMETER_SIZES,
    blend_transforms,
    compose,
    inverse,
    se3_from_params,
)
from learned_systems.visuomotor.servo import mask_centroids


@dc.dataclass
class ModelConfig:
    num_masks: int = 8
    """K: rigid parts (Baxter: 7 joints + background; boxes: 3)."""
    width: int = 32
    """Channels of the first conv layer; layer i has width · (1, 2, 4, 8, 8)[i]."""
    fc_width: int = 128
    control_dim: int = 7
    joint_dim: int = 7
    se3_kind: str = "axis_angle"
    local_deltas: bool = False
    """SE3-Pose-Net transitions: False, the thesis's Δp in the camera frame; True, Δp in
    each pose's own frame, D, turned into the camera frame's p ∘ D ∘ p⁻¹ (the authors'
    `local_delta_se3` option): a joint turning its link is then the same D wherever the
    arm is, if the pose's frame moves with the link."""
    mask_stride: int = 1
    """Masks decoded at 1/mask_stride of the input's height and width (a power of 2: the
    mask decoder stops log2(mask_stride) stages short), then nearest-upsampled to it (the
    centroid space keeps them coarse, `servo.at_masks`). At 2 the decoder's last, costliest
    stage goes: 3.8 against 8.1 ms at 120x160 (one thread; such a model did not servo).
    1: the thesis's full-resolution masks."""
    input_fold: int = 1
    """The encoder first folds each input_fold × input_fold block of the cloud's pixels into
    channels (`ConvEncoder`), so that its conv stages, and the masks, run at 1/input_fold
    of the input's height and width while every pixel still reaches the network: with 4,
    a 240x320 cloud costs about what a 60x80 one costs unfolded (10.4 against 7.4 ms for
    width 12, one thread, 20.6 at 120x160). Masks are decoded on that grid, further
    coarsened by `mask_stride` (`mask_grid_stride`)."""
    kinematic_chain: bool = False
    """SE3-Pose-Net encoders: poses 2 … K−1 are each predicted relative to the one before,
    p_k = p_{k−1} ∘ r_k (the authors' `use_kinchain` option), so that a joint's turn is
    one relative transform wherever the arm is; pose 0 (the background) and pose 1 stand
    alone. False: every pose in the camera frame (the thesis's)."""
    mask_mean_centers: bool = False
    """SE3-Pose-Net encoders: each pose's translation is its mask's weighted mean of the
    cloud's points plus the predicted offset (the authors' `pose_center` predwmaskmean),
    so that the poses carry each part's centroid and, with `local_deltas`, a part's
    predicted turn is about its own points. False (the thesis's): the translation as
    predicted, which training may leave a metre or more from its part
    (`evaluation.pose_geometry` measures both)."""
    center_offsets: bool = True
    """With `mask_mean_centers`: True, the predicted offset is added (the authors'); False,
    each pose's translation is its mask's mean point exactly, so that a local delta's
    turn is about the part's own centroid."""
    kernel_sizes: tuple[int, ...] = (3, 3, 3, 3, 3)
    """Odd kernel size of each of the conv encoder's 5 stages (the authors' pose encoder:
    9, 7, 5, 3, 3; decoders keep 3)."""
    pose_grid: tuple[int, int] = (3, 4)
    """SE3-Pose-Net encoders: the (rows, columns) the bottleneck map is average-pooled to
    before the pose head. The bottleneck's own size (2×3 at 60×80, 4×5 at 120×160, 8×10 at
    240×320: the input over 32, rounded up) feeds the whole map, as the authors' encoder
    does; a larger grid repeats the map's cells (the default at 60×80)."""
    sharpening: bool = True
    gamma_every: int = 500  # iterations per +1 on the sharpening exponent γ
    gamma_max: float = 100.0
    sigma_every: int = 1000  # iterations per +0.01 on the mask noise σ
    sigma_step: float = 0.01
    sigma_max: float = 0.1

    @property
    def mask_grid_stride(self) -> int:
        """Input pixels per mask pixel along each axis: input_fold · mask_stride."""
        return self.input_fold * self.mask_stride


class WeightSharpener(nn.Module):
    """m' = (m + ε)^γ / Σ_k (m_k + ε_k)^γ, ε ~ N(0, σ²) while training (thesis 2.2): γ grows
    by 1 every `gamma_every` steps up to γ_max, σ by `sigma_step` every `sigma_every` steps
    up to σ_max. The step counter is a buffer, so a resumed run continues the schedule."""

    def __init__(self, config: ModelConfig):
        super().__init__()
        self.config = config
        self.register_buffer("iteration", torch.zeros((), dtype=torch.long))

    @property
    def gamma(self) -> float:
        c = self.config
        return min(1.0 + int(self.iteration) // c.gamma_every, c.gamma_max)

    @property
    def sigma(self) -> float:
        c = self.config
        return min(c.sigma_step * (int(self.iteration) // c.sigma_every), c.sigma_max)

    def step(self) -> None:
        self.iteration += 1

    def forward(self, masks: torch.Tensor) -> torch.Tensor:
        if self.training and self.sigma > 0:
            masks = masks + self.sigma * torch.randn_like(masks)
        logs = masks.clamp_min(1e-12).log()
        return torch.softmax(self.gamma * logs, dim=1)

    def masks(self, logits: torch.Tensor) -> torch.Tensor:
        """The sharpened masks of logits (B, K, H, W): forward(softmax(logits)). Out of
        training (no noise) in one pass, softmax(γ·logits): the log of a softmax is the
        logits less a constant, so the two agree (to float rounding; masks below the 1e-12
        clamp stay negligible either way) at a third of the time (2.6 against 6.2 ms for
        8 × 8 × 60 × 80, one thread)."""
        if self.training:
            return self(torch.softmax(logits, dim=1))
        return torch.softmax(self.gamma * logits, dim=1)


def conv_block(cin: int, cout: int, kernel: int = 3) -> nn.Sequential:
    """Conv (odd `kernel`, same size out), BatchNorm, PReLU."""
    if kernel < 1 or kernel % 2 == 0:
        raise ValueError(f"a conv kernel size must be odd and positive, not {kernel}")
    return nn.Sequential(
        nn.Conv2d(cin, cout, kernel, padding=kernel // 2), nn.BatchNorm2d(cout), nn.PReLU(cout)
    )


def fc_block(cin: int, cout: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(cin, cout), nn.PReLU(cout))


def max_pool_2x2(x: torch.Tensor) -> torch.Tensor:
    """F.max_pool2d(x, 2, ceil_mode=True). For inputs that need no gradient, computed as
    two pairwise maxima (the same values, without argmax indices: 0.13 against 0.81 ms for
    a 12x60x80 map at batch 1, one thread, 3-13x in general); with autograd, max_pool2d,
    whose backward is 2x faster than the maxima's."""
    if x.requires_grad:
        return F.max_pool2d(x, 2, ceil_mode=True)
    h, w = x.shape[-2:]
    if h % 2 or w % 2:
        x = F.pad(x, (0, w % 2, 0, h % 2), value=float("-inf"))
    rows = torch.maximum(x[..., 0::2, :], x[..., 1::2, :])
    return torch.maximum(rows[..., 0::2], rows[..., 1::2])


class ConvEncoder(nn.Module):
    """5 conv + max-pool stages; returns every stage's features (for skip-adds). With
    `fold` f > 1 the input (B, cin, H, W) is first folded into (B, cin·f², H/f, W/f)
    (`F.pixel_unshuffle`: channel c·f² + i·f + j holds pixel (f·y + i, f·x + j) of channel
    c), so the stages run on the coarser `grid`. `kernels`: each stage's kernel size."""

    def __init__(self, cin: int, width: int, fold: int = 1, kernels=(3, 3, 3, 3, 3)):
        super().__init__()
        if fold < 1:
            raise ValueError(f"fold must be 1 or more, not {fold}")
        self.fold = fold
        self.channels = [width * m for m in (1, 2, 4, 8, 8)]
        if len(kernels) != len(self.channels):
            raise ValueError(f"give {len(self.channels)} kernel sizes, not {len(kernels)}")
        sizes = [cin * fold * fold] + self.channels
        self.stages = nn.ModuleList(
            conv_block(a, b, int(k)) for a, b, k in zip(sizes[:-1], sizes[1:], kernels, strict=True)
        )

    def grid(self, size) -> tuple[int, int]:
        """The (h, w) the stages start at for an (H, W) input; ValueError unless the fold
        divides both."""
        h, w = size
        if h % self.fold or w % self.fold:
            raise ValueError(f"a {h}x{w} input does not fold by {self.fold}: both must divide")
        return h // self.fold, w // self.fold

    def forward(self, x: torch.Tensor) -> list[torch.Tensor]:
        if self.fold > 1:
            self.grid(x.shape[-2:])
            x = F.pixel_unshuffle(x, self.fold)
        features = []
        for stage in self.stages:
            x = max_pool_2x2(stage(x))
            features.append(x)
        return features


class SkipDecoder(nn.Module):
    """5 upsample + conv stages with skip-adds of the encoder's features, then a 1x1 conv
    to `cout` channels at the input resolution; with `stride` 2^n the last n stages are
    left out and the output is at the input's resolution / 2^n (the encoder's features
    there: rounded up)."""

    def __init__(self, channels: list[int], cout: int, bottleneck_extra: int = 0, stride: int = 1):
        super().__init__()
        dropped = stride.bit_length() - 1
        if stride < 1 or stride != 1 << dropped or dropped >= len(channels):
            raise ValueError(
                f"stride must be a power of 2 below {1 << len(channels)}, not {stride}"
            )
        reverse = channels[::-1]  # e.g. 256 256 128 64 32
        self.inject = nn.Conv2d(reverse[0] + bottleneck_extra, reverse[0], 1)
        stages = len(channels) - dropped
        outs = (reverse[1:] + [reverse[-1]])[:stages]
        self.stages = nn.ModuleList(
            conv_block(a, b) for a, b in zip(reverse[:stages], outs, strict=True)
        )
        self.head = nn.Conv2d(outs[-1], cout, 1)

    def forward(self, features: list[torch.Tensor], size, extra: torch.Tensor | None = None):
        x = features[-1]
        if extra is not None:
            x = torch.cat([x, extra[..., None, None].expand(-1, -1, *x.shape[-2:])], dim=1)
        x = self.inject(x)
        skips = (features[-2::-1] + [None])[: len(self.stages)]
        for stage, skip in zip(self.stages, skips, strict=True):
            target = skip.shape[-2:] if skip is not None else size
            x = stage(F.interpolate(x, size=target, mode="nearest"))
            if skip is not None:
                x = x + skip
        return self.head(x)


def decoded_masks(
    logits: torch.Tensor,
    size,
    config: ModelConfig,
    sharpener: WeightSharpener,
    upsample: bool = True,
) -> torch.Tensor:
    """Masks (B, K, H, W) at `size` (H, W) from a mask decoder's logits (B, K, h, w):
    sharpened (or, without sharpening, a softmax), then, when they are coarser
    (`ModelConfig.mask_grid_stride`) and `upsample`, nearest-upsampled to `size`."""
    masks = sharpener.masks(logits) if config.sharpening else logits.softmax(1)
    if upsample and masks.shape[-2:] != tuple(size):
        masks = F.interpolate(masks, size=tuple(size), mode="nearest")
    return masks


class PoseHead(nn.Module):
    """3 FC layers from pooled features (and optional extra inputs) to K SE(3)s, the last
    layer zero-initialised so that the head starts at a chosen transform (identity)."""

    def __init__(self, cin: int, fc_width: int, k: int, kind: str, extra: int = 0):
        super().__init__()
        self.k, self.kind = k, kind
        size = PARAMETER_SIZES[kind]
        self.layers = nn.Sequential(
            fc_block(cin + extra, fc_width), fc_block(fc_width, fc_width // 2)
        )
        self.out = nn.Linear(fc_width // 2, k * size)
        nn.init.zeros_(self.out.weight)
        nn.init.zeros_(self.out.bias)
        if kind == "quaternion":
            with torch.no_grad():
                self.out.bias.view(k, size)[:, 3] = 1.0

    def params(self, x: torch.Tensor) -> torch.Tensor:
        return self.out(self.layers(x)).view(x.shape[0], self.k, -1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return se3_from_params(self.params(x), self.kind)


def control_encoder(config: ModelConfig, use_joints: bool) -> nn.Sequential:
    """2 FC layers on the control (and, for "+JA", the joint angles)."""
    size = config.control_dim + (config.joint_dim if use_joints else 0)
    half = config.fc_width // 2
    return nn.Sequential(fc_block(size, half), fc_block(half, half))


def control_input(batch: dict, use_joints: bool) -> torch.Tensor:
    if use_joints:
        return torch.cat([batch["control"], batch["joint_angles"]], dim=1)
    return batch["control"]


def pooled(features: torch.Tensor, grid: tuple[int, int] = (3, 4)) -> torch.Tensor:
    """The (B, C, h, w) map average-pooled to (rows, columns) `grid`, flattened."""
    return F.adaptive_avg_pool2d(features, tuple(grid)).flatten(1)


def _check_input(batch: dict, channels: int = 3) -> torch.Tensor:
    cloud = batch["cloud"]
    if cloud.ndim != 4 or cloud.shape[1] != channels:
        raise ValueError(f"cloud must be (B, {channels}, H, W), not {tuple(cloud.shape)}")
    if not torch.isfinite(cloud).all():
        raise ValueError("cloud holds NaN or inf values (invalid points must be 0)")
    return cloud


class JointReadout(nn.Module):
    """A supervised probe of the SE3-Pose-Net encoder's kind: its conv trunk and pooled
    three-layer FC head, regressing `joints` standardised joint angles from one cloud
    (B, 3, H, W) in metres. It asks whether such an encoder can read the arm's
    configuration at all (`learned_systems.flow.readout`)."""

    def __init__(self, width: int, fc_width: int, joints: int):
        super().__init__()
        self.encoder = ConvEncoder(3, width)
        self.head = nn.Sequential(
            fc_block(12 * self.encoder.channels[-1], fc_width),
            fc_block(fc_width, fc_width // 2),
            nn.Linear(fc_width // 2, joints),
        )

    def forward(self, cloud: torch.Tensor) -> torch.Tensor:
        return self.head(pooled(self.encoder(_check_input({"cloud": cloud}))[-1]))


class SE3Net(nn.Module):
    """SE3-Nets (thesis 2.2): cloud + control -> K masks and K SE(3) motions; the predicted
    next cloud is the transform layer's blend. `use_joints` adds joint angles to the
    control (the "+JA" variant); `config.sharpening = False` is the No-Penalty baseline."""

    def __init__(self, config: ModelConfig, use_joints: bool = False):
        super().__init__()
        self.config, self.use_joints = config, use_joints
        self.encoder = ConvEncoder(3, config.width, config.input_fold, config.kernel_sizes)
        self.control = control_encoder(config, use_joints)
        bottleneck = self.encoder.channels[-1]
        self.decoder = SkipDecoder(
            self.encoder.channels, config.num_masks, config.fc_width // 2, config.mask_stride
        )
        self.se3 = PoseHead(
            12 * bottleneck,
            config.fc_width,
            config.num_masks,
            config.se3_kind,
            config.fc_width // 2,
        )
        self.sharpener = WeightSharpener(config)

    def forward(self, batch: dict) -> dict:
        cloud = _check_input(batch)
        return self.motion(cloud, self.encoder(cloud), control_input(batch, self.use_joints))

    def motion(self, cloud: torch.Tensor, features: list[torch.Tensor], control: torch.Tensor):
        """`forward`'s outputs for controls (B, U) from clouds (B or 1, 3, H, W) and their
        conv features `encoder(cloud)`, which do not depend on the control: a controller
        encodes its one cloud once for a batch of B controls (batch-1 clouds and features
        are broadcast)."""
        u = self.control(control)
        features = [f.expand(len(u), *f.shape[1:]) for f in features]
        cloud = cloud.expand(len(u), *cloud.shape[1:])
        logits = self.decoder(features, self.encoder.grid(cloud.shape[-2:]), u)
        masks = decoded_masks(logits, cloud.shape[-2:], self.config, self.sharpener)
        transforms = self.se3(torch.cat([pooled(features[-1]), u], dim=1))
        next_cloud = blend_transforms(cloud, masks, transforms)
        return {"flow": next_cloud - cloud, "masks": masks, "transforms": transforms}


class PoseEncoder(nn.Module):
    """h_enc(x) -> (poses (B, N, 3, 4), masks (B, K, H, W)) (thesis 3.3.1); N = K poses
    unless `num_poses` says fewer (Dynamics-Nets' static background has none)."""

    def __init__(self, config: ModelConfig, use_joints: bool = False, num_poses: int | None = None):
        super().__init__()
        if config.mask_mean_centers and config.kinematic_chain:
            raise ValueError("mask-mean pose centres and a kinematic chain exclude each other")
        self.config, self.use_joints = config, use_joints
        self.encoder = ConvEncoder(3, config.width, config.input_fold, config.kernel_sizes)
        self.decoder = SkipDecoder(
            self.encoder.channels, config.num_masks, stride=config.mask_stride
        )
        extra = config.joint_dim if use_joints else 0
        rows, columns = config.pose_grid
        self.poses = PoseHead(
            rows * columns * self.encoder.channels[-1],
            config.fc_width,
            config.num_masks if num_poses is None else num_poses,
            config.se3_kind,
            extra,
        )
        self.sharpener = WeightSharpener(config)

    def forward(self, cloud: torch.Tensor, joint_angles: torch.Tensor | None = None):
        params, masks = self.pose_parameters(cloud, joint_angles)
        return self._poses_of(params, cloud, masks), masks

    def _poses_of(
        self, params: torch.Tensor, cloud: torch.Tensor, masks: torch.Tensor | None
    ) -> torch.Tensor:
        """The poses (B, N, 3, 4) of the pose head's parameters, chained along the arm
        when `ModelConfig.kinematic_chain` says so, centred on the masks' (B, K, H, W)
        means of the cloud (B, 3, H, W) m with `ModelConfig.mask_mean_centers`."""
        poses = se3_from_params(params, self.config.se3_kind)
        if self.config.mask_mean_centers:
            centers = mask_centroids(cloud, masks)[..., None]
            offsets = poses[..., 3:] if self.config.center_offsets else 0.0
            return torch.cat([poses[..., :3], offsets + centers], dim=-1)
        if not self.config.kinematic_chain:
            return poses
        chained = [poses[:, 0], poses[:, 1]]
        for k in range(2, poses.shape[1]):
            chained.append(compose(chained[-1], poses[:, k]))
        return torch.stack(chained, dim=1)

    def pose_parameters(self, cloud: torch.Tensor, joint_angles: torch.Tensor | None = None):
        """(pose parameters (B, K, P) of `se3_kind`, masks (B, K, H, W)): the poses before
        their conversion to transforms (Dynamics-Nets work on these vectors)."""
        features = self.encoder(cloud)
        return self._pose_head(features, joint_angles), self._masks(features, cloud.shape[-2:])

    def poses_alone(self, cloud: torch.Tensor, joint_angles: torch.Tensor | None = None):
        """(the poses (B, N, 3, 4) of `forward`, the conv features they came from) without
        running the mask decoder (at 60x80 it is half of the encoder's time): for
        controllers that need no masks; `masks_of(features, ...)` decodes them later
        (mask-mean centres, `ModelConfig.mask_mean_centers`, decode them here too)."""
        features = self.encoder(cloud)
        params = self._pose_head(features, joint_angles)
        masks = self._masks(features, cloud.shape[-2:]) if self.config.mask_mean_centers else None
        return self._poses_of(params, cloud, masks), features

    def masks_of(
        self, features: list[torch.Tensor], size: tuple[int, int], upsample: bool = True
    ) -> torch.Tensor:
        """The masks (B, K, H, W) of `forward` from `poses_alone`'s features of an (H, W)
        cloud; without `upsample`, at the decoder's own resolution (H, W divided by
        `ModelConfig.mask_grid_stride`, rounded up)."""
        return self._masks(features, size, upsample)

    def _masks(self, features: list[torch.Tensor], size, upsample: bool = True) -> torch.Tensor:
        logits = self.decoder(features, self.encoder.grid(size))
        return decoded_masks(logits, size, self.config, self.sharpener, upsample)

    def _pose_head(self, features: list[torch.Tensor], joint_angles: torch.Tensor | None):
        inputs = pooled(features[-1], self.config.pose_grid)
        if self.use_joints:
            inputs = torch.cat([inputs, joint_angles], dim=1)
        return self.poses.params(inputs)


class PoseTransition(nn.Module):
    """h_trans(p, u) -> Δp (thesis 3.3.2): 2 FC layers on each input, concatenated, 2 FC
    layers to K SE(3) deltas (zero-initialised: Δp starts at the identity), in the camera
    frame, or predicted in each pose's frame with `ModelConfig.local_deltas`."""

    def __init__(self, config: ModelConfig):
        super().__init__()
        self.config = config
        k, w = config.num_masks, config.fc_width
        self.pose = nn.Sequential(fc_block(12 * k, w), fc_block(w, w))
        self.control = nn.Sequential(fc_block(config.control_dim, w // 2), fc_block(w // 2, w // 2))
        self.delta = PoseHead(w + w // 2, w, k, config.se3_kind)

    def forward(self, poses: torch.Tensor, control: torch.Tensor) -> torch.Tensor:
        x = torch.cat([self.pose(poses.flatten(1)), self.control(control)], dim=1)
        delta = self.delta(x)
        if self.config.local_deltas:
            return compose(compose(poses, delta), inverse(poses))
        return delta


class SE3PoseNet(nn.Module):
    """SE3-Pose-Nets (thesis 3.3): encoder, transition, and the transform layer applied to
    the current cloud with the delta transforms; next poses p ⊕ Δp = Δp ∘ p."""

    def __init__(self, config: ModelConfig, use_joints: bool = False):
        super().__init__()
        self.config = config
        self.encoder = PoseEncoder(config, use_joints)
        self.transition = PoseTransition(config)
        self.sharpener = self.encoder.sharpener

    def forward(self, batch: dict) -> dict:
        cloud = _check_input(batch)
        poses, masks = self.encoder(cloud, batch.get("joint_angles"))
        deltas = self.transition(poses, batch["control"])
        next_cloud = blend_transforms(cloud, masks, deltas)
        out = {
            "flow": next_cloud - cloud,
            "masks": masks,
            "transforms": deltas,
            "poses": poses,
            "next_poses": compose(deltas, poses),
        }
        if self.training and "next_cloud" in batch:
            out["encoded_next_poses"], _ = self.encoder(
                batch["next_cloud"], batch.get("next_joint_angles")
            )
        return out


class FlowNet(nn.Module):
    """The Flow baseline: an encoder-decoder that predicts the flow directly from the cloud
    and the control (fused at the bottleneck). Flow (Large) doubles the width."""

    def __init__(self, config: ModelConfig, use_joints: bool = False):
        super().__init__()
        self.config, self.use_joints = config, use_joints
        if config.input_fold != 1:
            raise ValueError(
                f"the flow baseline predicts every pixel: input_fold must be 1, "
                f"not {config.input_fold}"
            )
        self.encoder = ConvEncoder(3, config.width, kernels=config.kernel_sizes)
        self.control = control_encoder(config, use_joints)
        self.decoder = SkipDecoder(self.encoder.channels, 3, config.fc_width // 2)
        nn.init.zeros_(self.decoder.head.weight)
        nn.init.zeros_(self.decoder.head.bias)

    def forward(self, batch: dict) -> dict:
        cloud = _check_input(batch)
        control = control_input(batch, self.use_joints)
        flow = self.decoder(self.encoder(cloud), cloud.shape[-2:], self.control(control))
        return {"flow": flow * (cloud[:, 2:3] > 0)}


class NoMotion(nn.Module):
    """Predicts zero flow: the error it gets is the data's own motion."""

    def __init__(self, config: ModelConfig, use_joints: bool = False):
        super().__init__()
        self.config = config
        self.dummy = nn.Parameter(torch.zeros(1), requires_grad=False)

    def forward(self, batch: dict) -> dict:
        return {"flow": torch.zeros_like(_check_input(batch))}


MODELS = {
    "se3posenet": (SE3PoseNet, {}, False),
    "se3posenet_ja": (SE3PoseNet, {}, True),
    "se3net": (SE3Net, {}, False),
    "se3net_ja": (SE3Net, {}, True),
    "se3net_large": (SE3Net, {"width_scale": 2}, False),
    "nopenalty": (SE3Net, {"sharpening": False}, False),
    "flow": (FlowNet, {}, False),
    "flow_ja": (FlowNet, {}, True),
    "flow_large": (FlowNet, {"width_scale": 2}, False),
    "nomotion": (NoMotion, {}, False),
}


def mask_decoder(model: nn.Module) -> SkipDecoder:
    """The decoder of an SE3-Net's or SE3-Pose-Net's masks; ValueError for a model
    without masks."""
    if isinstance(model, SE3Net):
        return model.decoder
    if isinstance(model, SE3PoseNet):
        return model.encoder.decoder
    raise ValueError(f"a {type(model).__name__} has no mask decoder")


def input_conv(model: nn.Module) -> nn.Conv2d:
    """The first conv of an SE3-Net's or SE3-Pose-Net's encoder, the layer that reads the
    cloud (a folded model's reads each block's f² pixels); ValueError for other models."""
    if isinstance(model, SE3Net):
        return model.encoder.stages[0][0]
    if isinstance(model, SE3PoseNet):
        return model.encoder.encoder.stages[0][0]
    raise ValueError(f"a {type(model).__name__} has no conv encoder of masks")


def for_inference(network: nn.Module, device: str | torch.device = "cpu") -> nn.Module:
    """A copy of `network` to run without gradients, on `device`: in eval mode, with each
    `conv_block`'s BatchNorm folded into its conv (the same outputs to float rounding) and
    its conv weights in channels_last memory format, which the CPU's conv kernels run
    faster (and with them the layers after, which keep the format). `network` itself is
    not changed. The systems that run networks in a diagram (`learned_systems.visuomotor.systems`)
    hold such copies; `make bench` (its inference section) times both."""
    fused = copy.deepcopy(network).eval()
    for block in fused.modules():
        if (
            isinstance(block, nn.Sequential)
            and len(block) > 1
            and isinstance(block[0], nn.Conv2d)
            and isinstance(block[1], nn.BatchNorm2d)
        ):
            block[0] = fuse_conv_bn_eval(block[0], block[1])
            block[1] = nn.Identity()
    return fused.to(device=torch.device(device), memory_format=torch.channels_last)


def make_model(name: str, config: ModelConfig) -> nn.Module:
    if name not in MODELS:
        raise ValueError(f"unknown model {name!r}; choose from {sorted(MODELS)}")
    cls, changes, use_joints = MODELS[name]
    config = dc.replace(config, **{k: v for k, v in changes.items() if k != "width_scale"})
    if "width_scale" in changes:
        config = dc.replace(
            config,
            width=config.width * changes["width_scale"],
            fc_width=config.fc_width * changes["width_scale"],
        )
    return cls(config, use_joints)
