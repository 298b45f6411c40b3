"""Dynamics-Nets' pose-space transition models (thesis 3.7.1), pure torch.

A pose vector p (B, P) holds the K poses' parameters (P = 6K for axis-angle: translation
and rotation vector per pose). Both transitions step a state vector, so that MPPI can roll
them out batched (`pose_space_rollout`):

* Linear (eq. 3.11): state s = (p, v), v the finite-differenced pose rate;
      w, b, o = h_lin(p, v);  a = c (w u + b);  v' = v + α a;  p' = p + α v' + o
  with α the time step and c = `acceleration_scale` (1: the thesis's equation). The
  acceleration is linear in the control u. With c = 1 and α = 0.02, h_lin must output
  w ~ 20 for the cart-pole's force (a one-step pose change α² w u); from a zero last
  layer, Adam got there too slowly: after 2000 iterations the force's effect was 1/6 of
  the data's. c = 1/α (h_lin outputs per-step rate changes) learned it.
* Recurrent: state s = (p, v, h), h a GRU's hidden state; the GRU reads (p, v, u) and a
  head maps its output to a correction of the coasting step: p' = p + α v + Δp(h'),
  v' = (p' − p) / α. (The thesis's GRU reads (p, u); without v, ours stayed at the
  no-motion level on the cart-pole: it had to recover velocities from differences of
  1e-2 between absolute poses in its memory.)

`train_sequences` fits a transition to pose sequences by open-loop multi-step prediction
(backpropagation through time), the way Dynamics-Nets are trained across sequences.
"""

from __future__ import annotations

import dataclasses as dc
from collections.abc import Callable

import numpy as np
import torch
from torch import nn

from diagrams.sim.model_assets import MODELS_DIR
from learned_systems.common.devices import module_device

SHIPPED_DYNAMICS_NET = MODELS_DIR / "checkpoints" / "dynamics_linear_cpu.pt"
"""The shipped cart-pole Dynamics-Net (Linear transition; models/checkpoints/README.md)."""
SHIPPED_RECURRENT_DYNAMICS_NET = MODELS_DIR / "checkpoints" / "dynamics_recurrent_cpu.pt"
"""The shipped Recurrent one, on the Linear one's encoder (models/checkpoints/README.md)."""


@dc.dataclass
class TransitionConfig:
    pose_dim: int = 18
    """P · K: P parameters per pose (6 for the thesis's axis-angle), K = 3 poses."""
    control_dim: int = 1
    hidden: int = 32
    """Width of the MLP layers (and the GRU): the Linear transition runs 20000 x 8 MPPI
    commands at ~54 Hz on 2 cores with 16, ~39 Hz with 32, ~18 Hz with 64."""
    alpha: float = 0.02
    """α of eq. 3.11: the time step (s)."""
    acceleration_scale: float = 1.0
    """c in a = c (w u + b) (module doc): 1 is eq. 3.11; 1/α has h_lin output rate
    changes per step."""


class LinearTransition(nn.Module):
    """Eq. 3.11 (see module doc). h_lin: a 2-hidden-layer ReLU MLP on (p, v) whose last
    layer starts at zero, so that an untrained model coasts (a = 0, o = 0). ReLU rather
    than ELU: 20000 x 8 MPPI rollouts spend a fifth of their time in ELU's exponentials."""

    def __init__(self, config: TransitionConfig):
        super().__init__()
        self.config = config
        p, m, h = config.pose_dim, config.control_dim, config.hidden
        self.h_lin = nn.Sequential(
            nn.Linear(2 * p, h), nn.ReLU(), nn.Linear(h, h), nn.ReLU(), nn.Linear(h, p * m + 2 * p)
        )
        nn.init.zeros_(self.h_lin[-1].weight)
        nn.init.zeros_(self.h_lin[-1].bias)

    @property
    def state_dim(self) -> int:
        return 2 * self.config.pose_dim

    def initial_state(self, previous_pose: torch.Tensor, pose: torch.Tensor) -> torch.Tensor:
        """s = (p_t, (p_t − p_{t−1}) / α) from two consecutive pose vectors."""
        return torch.cat([pose, (pose - previous_pose) / self.config.alpha], dim=-1)

    def observe(self, state: torch.Tensor, control: torch.Tensor, pose: torch.Tensor):
        """The state at a new measured pose, from the previous state (and control, unused):
        (p, (p − p_prev) / α)."""
        return self.initial_state(state[:, : self.config.pose_dim], pose)

    def parameters_of(self, state: torch.Tensor):
        """(w (B, P, m), b (B, P), o (B, P)) = h_lin(s)."""
        p, m = self.config.pose_dim, self.config.control_dim
        out = self.h_lin(state)
        return out[:, : p * m].view(-1, p, m), out[:, p * m : p * m + p], out[:, p * m + p :]

    def forward(self, state: torch.Tensor, control: torch.Tensor) -> torch.Tensor:
        p_dim, alpha = self.config.pose_dim, self.config.alpha
        pose, rate = state[:, :p_dim], state[:, p_dim:]
        w, b, o = self.parameters_of(state)
        acceleration = (w * control[:, None, :]).sum(-1) + b
        next_rate = rate + (alpha * self.config.acceleration_scale) * acceleration
        next_pose = pose + alpha * next_rate + o
        return torch.cat([next_pose, next_rate], dim=-1)

    @torch.no_grad()
    def rollout_step(self) -> Callable[[torch.Tensor, torch.Tensor], torch.Tensor]:
        """`forward` for rollouts (no autograd): step(states (N, 2P), controls (N, m)) ->
        the next states (N, 2P). h_lin's biases and eq. 3.11's constants are folded into
        its weights, and the states live feature-major in a (2P + 1, N) buffer of the
        step's (one per N; its last row is ones, for the first layer's bias), so that a
        step is five matrix products, two of which accumulate in place, and m + 1 row
        updates. With H = [h; 1] (h the second hidden layer), W_wj, W_b and W_o the rows of
        h_lin's last layer (bias column included) that output w_j, b and o, and β = α c:

            z_j = β W_wj H;  v' = v + β W_b H + Σ_j u_j z_j;  p' = p + α v' + W_o H

        The states returned are a view of that buffer; a states tensor that is not the
        last view returned (a rollout's start) is copied in first, so the caller's start
        state is left untouched. A start whose rows are one state broadcast (stride 0, as
        `batched_rollout` passes it) has one H, so its step is an outer product in u.
        20000 x 8 MPPI rollouts: 1.2-1.3x the speed of stepping row-major states in place."""
        c = self.config
        p, m, h, alpha = c.pose_dim, c.control_dim, c.hidden, c.alpha
        beta = alpha * c.acceleration_scale
        first, second, last = self.h_lin[0], self.h_lin[2], self.h_lin[4]
        rows = torch.cat([last.weight, last.bias[:, None]], dim=1)  # (P m + 2P, h + 1)
        # (P m, h + 1), control j's rows in block j
        per_control = beta * rows[: p * m].view(p, m, -1).transpose(0, 1).reshape(p * m, -1)
        rate_base, offset = beta * rows[p * m : p * m + p], rows[p * m + p :]
        # a broadcast start's step: s' = (p + α v, v) + start_base H + (start_per_control H) u
        start_base = torch.cat([alpha * rate_base + offset, rate_base])  # (2P, h + 1)
        start_per_control = torch.cat([alpha * per_control, per_control])  # (2P m, h + 1)
        w1 = torch.cat([first.weight, first.bias[:, None]], dim=1)  # (h, 2P + 1)
        w2 = torch.cat([second.weight, second.bias[:, None]], dim=1)  # (h, h + 1)
        buffers: dict[tuple, tuple[torch.Tensor, ...]] = {}

        def step(states: torch.Tensor, controls: torch.Tensor) -> torch.Tensor:
            key = (states.shape[0], states.device, states.dtype)
            like = {"device": states.device, "dtype": states.dtype}
            if key not in buffers:
                n = states.shape[0]
                state = torch.ones(2 * p + 1, n, **like)
                first_hidden = torch.ones(h + 1, n, **like)
                hidden = torch.ones(h + 1, n, **like)
                buffers[key] = state, first_hidden, hidden, torch.empty(p * m, n, **like)
            state, first_hidden, hidden, rate_changes = buffers[key]
            if states.shape[0] > 1 and states.stride(0) == 0:
                start = torch.ones(2 * p + 1, 1, **like)
                start[: 2 * p, 0] = states[0]
                start_hidden = torch.ones(h + 1, 1, **like)
                start_hidden[:h] = (w2[:, :h] @ (w1 @ start).relu_() + w2[:, h:]).relu_()
                start[:p].add_(start[p : 2 * p], alpha=alpha)
                base = start[: 2 * p] + start_base @ start_hidden
                gains = (
                    (start_per_control @ start_hidden)
                    .view(2, m, p)
                    .transpose(1, 2)
                    .reshape(2 * p, m)
                )
                torch.addmm(base, gains, controls.T, out=state[: 2 * p])
                return state[: 2 * p].T
            if states.data_ptr() != state.data_ptr():
                state[: 2 * p].copy_(states.T)
            pose, rate = state[:p], state[p : 2 * p]
            torch.mm(w1, state, out=first_hidden[:h]).relu_()
            torch.mm(w2, first_hidden, out=hidden[:h]).relu_()  # row h stays ones
            torch.mm(per_control, hidden, out=rate_changes)
            rate.addmm_(rate_base, hidden)
            for j in range(m):
                # a contiguous copy of the column: broadcasting a strided one is 3-4x slower
                rate.addcmul_(rate_changes[j * p : (j + 1) * p], controls[:, j].contiguous())
            pose.add_(rate, alpha=alpha).addmm_(offset, hidden)
            return state[: 2 * p].T

        return step


class RecurrentTransition(nn.Module):
    """A GRU over (p, v, u) and a zero-initialised head to the correction Δp of the
    coasting step (see module doc): an untrained model coasts, like the Linear one."""

    def __init__(self, config: TransitionConfig):
        super().__init__()
        self.config = config
        p, m, h = config.pose_dim, config.control_dim, config.hidden
        self.inputs = nn.Sequential(nn.Linear(2 * p + m, h), nn.ELU())
        self.gru = nn.GRUCell(h, h)
        self.head = nn.Linear(h, p)
        nn.init.zeros_(self.head.weight)
        nn.init.zeros_(self.head.bias)

    @property
    def state_dim(self) -> int:
        return 2 * self.config.pose_dim + self.config.hidden

    def initial_state(self, previous_pose: torch.Tensor, pose: torch.Tensor) -> torch.Tensor:
        """s = (p_t, (p_t − p_{t−1}) / α, h = 0) from two consecutive pose vectors."""
        rate = (pose - previous_pose) / self.config.alpha
        hidden = torch.zeros(pose.shape[0], self.config.hidden, device=pose.device)
        return torch.cat([pose, rate, hidden], dim=-1)

    def _memory(self, state: torch.Tensor, control: torch.Tensor) -> torch.Tensor:
        """The GRU's next hidden state after reading (p, v, u)."""
        p2 = 2 * self.config.pose_dim
        return self.gru(self.inputs(torch.cat([state[:, :p2], control], -1)), state[:, p2:])

    def observe(self, state: torch.Tensor, control: torch.Tensor, pose: torch.Tensor):
        """The state at a new measured pose: the GRU reads the previous pose, rate and the
        control applied since; the measured pose and its finite-differenced rate replace
        the predicted ones."""
        p_dim = self.config.pose_dim
        rate = (pose - state[:, :p_dim]) / self.config.alpha
        return torch.cat([pose, rate, self._memory(state, control)], dim=-1)

    def forward(self, state: torch.Tensor, control: torch.Tensor) -> torch.Tensor:
        p_dim, alpha = self.config.pose_dim, self.config.alpha
        pose, rate = state[:, :p_dim], state[:, p_dim : 2 * p_dim]
        hidden = self._memory(state, control)
        next_pose = pose + alpha * rate + self.head(hidden)
        return torch.cat([next_pose, (next_pose - pose) / alpha, hidden], dim=-1)

    def rollout_step(self) -> Callable[[torch.Tensor, torch.Tensor], torch.Tensor]:
        """The step for rollouts: `forward` itself (it returns new states)."""
        return self


TRANSITIONS = {"linear": LinearTransition, "recurrent": RecurrentTransition}


def make_transition(kind: str, config: TransitionConfig) -> nn.Module:
    if kind not in TRANSITIONS:
        raise ValueError(f"unknown transition {kind!r}; known: {', '.join(TRANSITIONS)}")
    return TRANSITIONS[kind](config)


def open_loop(transition: nn.Module, poses: torch.Tensor, controls: torch.Tensor) -> torch.Tensor:
    """Predicted poses (B, T − 2, P) for frames 2..T−1 of pose sequences (B, T, P), from
    frames 0 and 1 and the controls (B, T − 1, m) (control t moves frame t to t + 1)."""
    if poses.shape[1] < 3 or controls.shape[1] != poses.shape[1] - 1:
        raise ValueError(
            f"need T >= 3 poses and T - 1 controls, got {poses.shape[1]} and {controls.shape[1]}"
        )
    state = transition.initial_state(poses[:, 0], poses[:, 1])
    predicted = []
    for t in range(1, poses.shape[1] - 1):
        state = transition(state, controls[:, t])
        predicted.append(state[:, : transition.config.pose_dim])
    return torch.stack(predicted, dim=1)


def pose_prediction_loss(predicted: torch.Tensor, poses: torch.Tensor) -> torch.Tensor:
    """‖prediction − encoding‖² per frame, averaged: `open_loop`'s predictions (B, T − 2, P)
    against the sequences' poses (B, T, P) of frames 2..T−1."""
    return (predicted - poses[:, 2:]).pow(2).sum(-1).mean()


def multi_step_error(
    transition: nn.Module, poses: torch.Tensor, controls: torch.Tensor
) -> torch.Tensor:
    """Mean squared open-loop error per horizon step, (T − 2,)."""
    with torch.no_grad():
        return ((open_loop(transition, poses, controls) - poses[:, 2:]) ** 2).mean(dim=(0, 2))


def checked_window(window: int | None, frames: int) -> int:
    """The window length for sequences of `frames` frames (None: whole sequences);
    ValueError unless 3 <= window <= frames."""
    window = frames if window is None else window
    if not 3 <= window <= frames:
        raise ValueError(f"window must be 3 .. {frames} frames (the sequences'), not {window}")
    return window


def random_windows(
    poses: torch.Tensor,
    controls: torch.Tensor,
    batch_size: int,
    window: int | None = None,
    generator: torch.Generator | None = None,
) -> tuple[torch.Tensor, torch.Tensor]:
    """A training batch of `batch_size` sequences drawn with replacement from pose
    sequences (N, T, P) with controls (N, T − 1, m): whole sequences, or with `window`
    W (3 <= W <= T) a run of W consecutive frames from each, starting at a random frame:
    (poses (B, W, P), the W − 1 controls between them (B, W − 1, m))."""
    frames = poses.shape[1]
    window = checked_window(window, frames)
    index = torch.randint(len(poses), (batch_size,), generator=generator)
    start = torch.randint(frames - window + 1, (batch_size, 1), generator=generator)
    frame = start + torch.arange(window)  # (B, W)
    rows = index[:, None]
    return poses[rows, frame], controls[rows, frame[:, :-1]]


def train_sequences(
    transition: nn.Module,
    poses: torch.Tensor,
    controls: torch.Tensor,
    iterations: int = 300,
    batch_size: int = 32,
    lr: float = 1e-3,
    seed: int = 0,
    window: int | None = None,
    progress: Callable[[int, float], None] | None = None,
) -> list[float]:
    """Fits `transition` to pose sequences (N, T, P) with controls (N, T − 1, m) by the
    open-loop multi-step loss (every predicted step counts), over whole sequences or
    `window`-frame runs of them (`random_windows`); returns the loss curve."""
    generator = torch.Generator().manual_seed(seed)
    optimizer = torch.optim.Adam(transition.parameters(), lr=lr)
    losses = []
    for iteration in range(iterations):
        batch = random_windows(poses, controls, min(batch_size, len(poses)), window, generator)
        loss = pose_prediction_loss(open_loop(transition, *batch), batch[0])
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(loss.item())
        if progress is not None:
            progress(iteration, losses[-1])
    return losses


def pose_space_rollout(
    transition: nn.Module,
    goal_pose: torch.Tensor,
    control_cost: float = 0.0,
    control_scale: float = 1.0,
):
    """An MPPI rollout cost in the learned pose space: Σ_t ‖p_t − p_goal‖² (+ control_cost
    ‖u‖²) along the transition's predictions (thesis: latent-space losses); the transition
    sees the controls times `control_scale` (> 0); it steps by its `rollout_step()`."""
    from learned_systems.dynamics.mppi import batched_rollout

    if control_scale <= 0:
        raise ValueError(f"control_scale must be positive, not {control_scale}")
    p_dim = transition.config.pose_dim
    scaled_control_cost = control_cost / control_scale**2  # the cost sees scaled controls

    differences: dict[tuple, torch.Tensor] = {}  # p − p_goal per (N, device, dtype)

    def cost(states, scaled_controls):
        key = (states.shape[0], states.device, states.dtype)
        if key not in differences:  # laid out like the states (feature-major for Linear)
            differences[key] = torch.empty_like(states[:, :p_dim])
        difference = torch.sub(states[:, :p_dim], goal_pose, out=differences[key])
        total = difference.square_().sum(-1)
        if control_cost:
            total = total + scaled_control_cost * scaled_controls.square().sum(-1)
        return total

    step, weights_seen = None, None

    def rollout(state: torch.Tensor, controls: torch.Tensor) -> torch.Tensor:
        nonlocal step, weights_seen
        # One step function while the weights stay as they are, so that its folded weights
        # and work buffers are kept (allocating and first touching a Linear one's took 3 ms
        # of a 20000 x 8 MPPI command); training in place bumps the parameters' versions.
        weights = tuple((p.data_ptr(), p._version) for p in transition.parameters())
        if weights != weights_seen:
            step, weights_seen = transition.rollout_step(), weights
        scaled = controls if control_scale == 1 else control_scale * controls
        return batched_rollout(step, cost)(state, scaled)

    return rollout


# --------------------------------------------------------------------------- the whole net


@dc.dataclass
class DynamicsNetConfig:
    """Dynamics-Nets (thesis 3.7.1): an SE3-Pose-Net encoder (K poses and masks from a
    point cloud) and a pose-space transition, trained over sequences."""

    transition: str = "linear"
    """The pose-space transition (`TRANSITIONS`): the thesis's "linear" (eq. 3.11) or
    "recurrent" (a GRU over pose, velocity and control)."""
    num_masks: int = 3
    """K, the masks and poses (background, cart, pole)."""
    width: int = 8
    """The encoder's first conv channels."""
    fc_width: int = 64
    hidden: int = 32
    """Width of the transition's MLP layers (and the GRU's state)."""
    alpha: float = 0.02
    acceleration_scale: float = 50.0
    """The Linear transition's c (module doc): 1/α at the default α (set it with α). With
    the thesis's 1, the force's effect on the cart-pole's poses trained to 1/6 of the
    data's in 2000 iterations."""
    control_dim: int = 1
    control_scale: float = 0.01
    """The transition sees control x control_scale (cart-pole: force / 100 N, in [-1, 1])."""
    consistency_weight: float = 10.0
    gamma_every: int = 200
    """Mask sharpening: +1 on γ every this many iterations (SE3-Pose-Nets use 500)."""
    encoder_flow_weight: float = 1.0
    """Weight of the encoder flow loss (not in the thesis; see `sequence_losses`)."""
    warmup_iterations: int = 500
    """Iterations trained on the encoder flow loss alone before the transition's losses
    join (not in the thesis; see `sequence_losses`)."""
    detach_transition_inputs: bool = True
    """Open-loop predictions start from the encoded poses without a gradient into the
    encoder (not in the thesis; see `sequence_losses`)."""
    detach_anchor: bool = False
    """Nor does their flow loss reach the anchor frame's masks and pose (not in the
    thesis; see `sequence_losses`)."""
    transition_pose_weight: float = 0.0
    """Weight of a loss training the transition to predict the encoded poses (not in the
    thesis: its consistency loss trains the encoder only; see `sequence_losses`)."""
    static_background: bool = False
    """Mask 0 is the background: its pose is the identity, not encoded (not in the
    thesis); the pose vector then holds K − 1 poses. On the cart-pole it took the whole
    background and halved the encoder flow loss of a 600-iteration warm-up, but left the
    third mask empty; in full runs, once the transition joined, every pixel slid to the
    background (without `transition_pose_weight`, after the predictions of the empty
    mask's pose, which no flow constrains, diverged; with it, without)."""
    residual_part_weight: float = 0.0
    """Weight of our residual-part loss (see `sequence_losses`): the last mask's pose also
    fits the moving points that the mask before it explains worst. On the cart-pole, with
    a static background from iteration 300, it gave the pole a mask of its own in three
    warm-ups of seven, which nothing else
    tried did."""
    residual_part_start: int = 300
    """Iteration from which the residual-part loss applies (before it, the previous part
    takes the moving scene)."""
    mask_supervision: float = 0.0
    """Weight of `losses.mask_label_loss` on the anchor frame's masks against the
    simulator's labels (mask k for label k: background, cart, pole; not in the thesis,
    whose masks are unsupervised; as `train.py --mask-supervision` for SE3-Pose-Nets)."""
    blend_with_labels: bool = False
    """The flow losses move the anchor frame's points by the simulator's labels as one-hot
    masks (batch["labels"]) instead of the predicted masks (not in the thesis). Trained
    with the predicted masks, whose pole mask leaks onto background and cart pixels (static
    points weigh 1/β = 1000 in the normalized loss), the pole's pose change stays a
    sideways shift; fine-tuning a mask-supervised encoder with the labels turns it."""
    pose_init_std: float = 0.0
    """Standard deviation of the pose head's initial weights (0: zero, every pose starts
    at `pose_origin` whatever the cloud; the warm-ups that gave the pole its mask used
    0.01)."""
    se3_kind: str = "axis_angle"
    """The poses' parameterisation (`se3.PARAMETER_SIZES`). "rotation_6d" follows a pole
    turning through 360° continuously, which axis-angle cannot, but the transition's
    predicted 6-D vectors drift in scale (the transforms ignore it): in a 2500-iteration
    run their pose consistency loss grew to 1e13 and the encoder collapsed."""
    pose_origin: tuple[float, float, float] = (0.0, 0.0, 1.5)
    """Where every pose's translation starts, camera frame (m): the scene's centre (the
    cart-pole's rail is 1.5 m in front of its camera), so that the poses' rotations start
    about the scene rather than about the camera."""


class DynamicsNet(nn.Module):
    """encode(clouds) -> pose vectors p (N, P·K) and masks; `sequence_losses` runs the
    open-loop multi-step prediction of a batch of sequences and scores it with the flow
    loss (each frame-1 point moved by its mask-blended pose change, against where it
    really is), the pose consistency loss (no gradient into the prediction) and our
    encoder flow loss (the encoded poses' own flow)."""

    def __init__(self, config: DynamicsNetConfig):
        from learned_systems.common.se3 import PARAMETER_SIZES
        from learned_systems.flow.networks import ModelConfig, PoseEncoder

        super().__init__()
        self.config = config
        self.num_poses = config.num_masks - int(config.static_background)
        self.encoder = PoseEncoder(
            ModelConfig(
                num_masks=config.num_masks,
                width=config.width,
                fc_width=config.fc_width,
                control_dim=config.control_dim,
                gamma_every=config.gamma_every,
                se3_kind=config.se3_kind,
            ),
            num_poses=self.num_poses,
        )
        self.pose_size = PARAMETER_SIZES[config.se3_kind]
        with torch.no_grad():  # every parameterisation starts with the translation
            self.encoder.poses.out.bias.view(self.num_poses, -1)[:, :3] = torch.tensor(
                config.pose_origin
            )
            if config.pose_init_std:
                self.encoder.poses.out.weight.normal_(0.0, config.pose_init_std)
        self.sharpener = self.encoder.sharpener
        self.transition = make_transition(
            config.transition,
            TransitionConfig(
                self.pose_size * self.num_poses,
                config.control_dim,
                config.hidden,
                config.alpha,
                config.acceleration_scale,
            ),
        )

    def part_transforms(self, poses: torch.Tensor) -> torch.Tensor:
        """Pose vectors (B, P·N) -> every mask's transform (B, K, 3, 4), camera frame; the
        identity for a static background."""
        from learned_systems.common.se3 import se3_from_params

        b = len(poses)
        transforms = se3_from_params(poses.view(b, self.num_poses, -1), self.config.se3_kind)
        if not self.config.static_background:
            return transforms
        return torch.cat([torch.eye(3, 4).to(transforms).expand(b, 1, 3, 4), transforms], 1)

    def encode(self, clouds: torch.Tensor):
        """(pose vectors (N, P·N_poses), masks (N, K, H, W)) of clouds (N, 3, H, W). 6-D
        rotations are returned canonical (their orthonormalised columns), since the
        parameterisation ignores their scale: left free, it drifted without bound in
        training once the transition joined (pose consistency 2e4 within 200 iterations)."""
        params, masks = self.encoder.pose_parameters(clouds)
        if self.config.se3_kind == "rotation_6d":
            from learned_systems.common.se3 import rotation_6d_to_matrix

            columns = rotation_6d_to_matrix(params[..., 3:])[..., :2].transpose(-1, -2)
            identity = torch.eye(3, dtype=params.dtype, device=params.device)[:2]
            params = torch.cat([params[..., :3], (columns - identity).flatten(-2)], dim=-1)
        return params.flatten(1), masks

    def scaled_controls(self, controls: torch.Tensor) -> torch.Tensor:
        """The controls (B, T, m) of a sequence as its transition sees them: the T − 1 that
        move each frame to the next, times control_scale."""
        return controls[:, :-1] * self.config.control_scale

    def sequence_losses(
        self, batch: dict, anchor: int = 1, warmup: bool = False, residual_part: bool = False
    ) -> dict:
        """The losses of a batch of sequences (clouds (B, T, 3, H, W), controls (B, T, 1),
        flows (B, T, 3, H, W) from frame `anchor`):

        * flow_loss: the thesis's, on the open-loop predictions of frames 2..T-1;
        * pose_loss: the thesis's consistency, ‖prediction (no gradient) − encoding‖²;
        * encoder_flow_loss (ours): the flow loss of the encoded poses themselves, each
          frame's pose change from the anchor applied to the anchor's masked points, over
          every frame but the anchor. Without it (measured on the cart-pole) the first
          open-loop predictions, extrapolating velocities finite-differenced from an
          untrained encoder, fly far off, and the encoder answers by making every frame's
          poses equal (std 6e-5 across a sequence): the flow loss stays at no motion.

        With `detach_transition_inputs` (ours) the predictions start from the encoded poses
        without a gradient into the encoder: measured over 400 iterations after the
        warm-up, the validation flow loss fell to 0.088-0.097 against no motion's 0.114
        with it, and stayed at 0.108-0.12 without it. With `detach_anchor` (ours) their
        flow loss does not reach the anchor's masks and pose either: with a static
        background, 200 iterations on from the end of the warm-up (encoder flow 0.049)
        ended at 0.049 (predictions 0.099) with it and 0.11 (0.12) without it.

        * transition_pose_loss (ours, when `transition_pose_weight` > 0): the consistency's
          value with the gradient reversed, ‖prediction − encoding (no gradient)‖²: it ties
          the predictions of poses no flow constrains (an empty mask's) to the encoder.

        * residual_part_loss (ours, when `residual_part` and `residual_part_weight` > 0): on
          each frame, the normalized 3D error of the last mask's pose change alone on every
          moving anchor point, weighted by that point's error under the previous mask's
          pose change (no gradient through the weights; they sum to 1 per sequence). The
          last pose thus fits what the previous one leaves unexplained, without its mask,
          so that it is not held at rest by the static points its mask still covers (the
          pinning that kept the pole in the cart's mask).

        * mask_loss (ours, when `mask_supervision` > 0): `losses.mask_label_loss` of the
          anchor frame's masks against batch["labels"].

        With `blend_with_labels` the flow losses blend the anchor's points with the labels'
        one-hot masks rather than the predicted ones.

        loss = encoder_flow_weight · encoder_flow_loss (+ residual_part_weight ·
        residual_part_loss) (+ mask_supervision · mask_loss) (+ flow_loss +
        consistency_weight · pose_loss + transition_pose_weight · transition_pose_loss
        unless `warmup`)."""
        from learned_systems.common.se3 import blend_transforms, compose, inverse
        from learned_systems.flow.losses import (
            MOVING,
            mask_label_loss,
            normalized_3d_loss,
            one_hot_masks,
            residual_fit_loss,
        )

        clouds, controls, flows = batch["clouds"], batch["controls"], batch["flows"]
        b, t = clouds.shape[:2]
        poses, masks = self.encode(clouds.flatten(0, 1))
        poses = poses.view(b, t, -1)
        cloud, anchor_masks = clouds[:, anchor], masks.view(b, t, *masks.shape[1:])[:, anchor]
        valid = cloud[:, 2] > 0
        start_inverse = inverse(self.part_transforms(poses[:, anchor]))

        blend_masks = anchor_masks
        if self.config.blend_with_labels:
            blend_masks = one_hot_masks(batch["labels"], anchor_masks.shape[1]).to(anchor_masks)

        def flow_loss(pose: torch.Tensor, frame: int, detached: bool = False) -> torch.Tensor:
            start, weights = (start_inverse, blend_masks)
            if detached:
                start, weights = start.detach(), weights.detach()
            change = compose(self.part_transforms(pose), start)
            flow = blend_transforms(cloud, weights, change) - cloud
            return normalized_3d_loss(flow, flows[:, frame], valid)

        def residual_part_loss(frame: int) -> torch.Tensor:
            change = compose(self.part_transforms(poses[:, frame]), start_inverse)
            target = flows[:, frame].flatten(2)
            moving = (target.norm(dim=1) > MOVING) & valid.flatten(1)
            return residual_fit_loss(cloud.flatten(2), target, moving, change[:, -2], change[:, -1])

        frames = [f for f in range(t) if f != anchor]
        encoder_flow = torch.stack([flow_loss(poses[:, f], f) for f in frames]).mean()
        losses = {"encoder_flow_loss": encoder_flow}
        loss = self.config.encoder_flow_weight * encoder_flow
        if residual_part and self.config.residual_part_weight:
            residual = torch.stack([residual_part_loss(f) for f in frames]).mean()
            losses["residual_part_loss"] = residual
            loss = loss + self.config.residual_part_weight * residual
        if self.config.mask_supervision:
            label_fit = mask_label_loss(anchor_masks, batch["labels"], valid)
            losses["mask_loss"] = label_fit
            loss = loss + self.config.mask_supervision * label_fit
        if not warmup:
            c = self.config
            inputs = poses.detach() if c.detach_transition_inputs else poses
            predicted = open_loop(self.transition, inputs, self.scaled_controls(controls))
            flow = torch.stack(
                [
                    flow_loss(predicted[:, i], i + 2, c.detach_anchor)
                    for i in range(predicted.shape[1])
                ]
            ).mean()
            pose_loss = pose_prediction_loss(predicted.detach(), poses)
            losses.update(flow_loss=flow, pose_loss=pose_loss)
            loss = loss + flow + c.consistency_weight * pose_loss
            if c.transition_pose_weight:
                prediction = pose_prediction_loss(predicted, poses.detach())
                losses["transition_pose_loss"] = prediction
                loss = loss + c.transition_pose_weight * prediction
        losses["loss"] = loss
        return losses


def pose_space_fit(model: DynamicsNet, data, limit: int = 200) -> dict:
    """The check of thesis Fig. 3.12: encodes `limit` sequences of `data` (a
    `datasets.Sequences`) and fits the true cart x, sin and cos of the pole angle linearly
    from the pose vector: R^2 of each, and the single dimension best correlated with each
    (|r|); "_arrays" holds (poses, joints)."""
    poses, joints = [], []
    device = module_device(model)
    with torch.no_grad():
        for i in range(min(limit, len(data))):
            item = data[i]
            p, _ = model.encode(item["clouds"].to(device))
            poses.append(p.cpu().numpy())
            joints.append(item["joints"].numpy())
    P, J = np.concatenate(poses), np.concatenate(joints)
    targets = {"cart_x": J[:, 0], "pole_sin": np.sin(J[:, 1]), "pole_cos": np.cos(J[:, 1])}
    design = np.concatenate([P, np.ones((len(P), 1))], axis=1)
    fit = {}
    for name, y in targets.items():
        w, *_ = np.linalg.lstsq(design, y, rcond=None)
        residual = y - design @ w
        r2 = 1 - residual.var() / y.var()
        single = [
            abs(np.corrcoef(P[:, d], y)[0, 1]) if P[:, d].std() > 0 else 0
            for d in range(P.shape[1])
        ]
        fit[name] = {
            "r2": float(r2),
            "best_dim": int(np.argmax(single)),
            "best_corr": float(max(single)),
        }
    fit["_arrays"] = (P, J)
    return fit


def mask_weights_by_label(model: DynamicsNet, batch: dict, anchor: int = 1) -> dict:
    """{true label name: [its pixels' mean weight on each mask]} on a batch of sequences
    (`datasets.Sequences`, labels of the anchor frame): which mask took which part."""
    with torch.no_grad():
        _, masks = model.encode(batch["clouds"][:, anchor])
    names = ("background", "cart", "pole")
    return {
        name: [
            round(float(masks[:, k][batch["labels"] == label].mean()), 3)
            for k in range(masks.shape[1])
        ]
        for label, name in enumerate(names)
        if (batch["labels"] == label).any()
    }
