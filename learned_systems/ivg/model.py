"""Imagined Value Gradients (thesis ch. 4): the latent model, the policy and their losses,
as plain nn.Modules and functions (no Drake, no processes: see learned_systems.ivg.training).

Shapes: B sequences of L = H + N control steps; observations are dicts of tensors
  images   (B, L, 6, S, S) float in [0, 1]   (pixel agents)
  proprio  (B, L, 17)                        (always)
  features (B, L, F)                         (state agents: object features, Table 4.2)
with actions (B, L, 5), rewards (B, L, M), the behaviour policy's log-probabilities (B, L)
and the task index (B,). Step t holds o^t, the action a^t taken there, and the reward r^t
received for it.

Choices where the thesis is silent or inconsistent (each documented where it is made):
- The image decoder starts from a linear layer to C x 8 x 8 with C = decoder width (the
  text's "2048-D reshaped to 64 x 8 x 8" is 4096-D: the paper config uses 4096).
- Eq. 4.22 adds +lambda log(pi/p) to the reward; maximising that would drive the policy
  away from the prior, so the regulariser is subtracted (the KL penalty the text means).
- N = 0 (SVG(0), thesis Fig. 4.17's IVG(0)) optimises a learned Q(h, a) on the encoded
  latents; the model losses stay on as an auxiliary signal, as the thesis's IVG(0) does.
"""

from __future__ import annotations

import dataclasses as dc
import math

import torch
import torch.nn.functional as F
from torch import nn

ACTION_SIZE = 5
PROPRIO_SIZE = 17


AGENTS = ("ivg", "mpo")


@dc.dataclass
class IVGConfig:
    """Every size and hyper-parameter of the agent; the defaults are the thesis's (4.5.3-4.5.4)."""

    # observations
    pixels: bool = True
    """Images (and proprioception) in; False: object features and proprioception."""
    image_size: int = 64
    feature_size: int = 32
    """Object features (16 per object, Table 4.2) of a state agent."""
    num_rewards: int = 1
    """M: reward channels; the policy and value are conditioned on the task when M > 1."""
    # model
    conv_width: int = 32
    """Channels of the first conv; the 3 strided residual blocks use (1, 2, 2) x this."""
    proprio_hidden: int = 100
    encoder_hidden: int = 256
    latent_size: int = 128
    transition_hidden: int = 256
    decoder_width: int = 64
    """Channels of the 8 x 8 decoder seed (the paper's linear layer: 64 x 8 x 8 = 4096)."""
    decoder_hidden: int = 256
    head_hidden: int = 200
    policy_hidden: int = 200
    decoded_frames: int | None = None
    """How many of the predicted frames (from the first) are decoded to images; None = all."""
    # losses and learning
    history: int = 3
    """H: observations encoded before the open-loop rollout."""
    model_horizon: int = 5
    """N of the model loss (eq. 4.7)."""
    policy_horizon: int = 5
    """N of the imagined value gradient (eq. 4.24); 0 = SVG(0) on a learned Q."""
    reward_weight: float = 1.0  # alpha
    value_weight: float = 1.0  # beta
    consistency_weight: float = 1.0  # zeta
    kl_weight: float = 0.01
    """λ of eq. 4.22: the weight of the policy's KL to the prior N(0, I) in the regularised
    reward (the thesis's IVG 0.01, its SVG(0) 1e-3)."""
    discount: float = 0.99
    rho_clip: float = 1.0
    learning_rate: float = 5e-5
    """Adam's learning rate for the model and the policy (MPO: also its critic)."""
    batch_size: int = 32
    target_period: int = 100
    """Learner updates between copies of the online network to the target network."""
    min_std: float = 0.01
    # the agent
    agent: str = "ivg"
    """"ivg": IVG(N), or SVG(0) with policy_horizon 0; "mpo": the MPO baseline
    (learned_systems.ivg.mpo), which uses the observations, history, sequence length,
    policy_hidden, discount, learning_rate, batch_size, target_period and min_std above,
    and the fields below."""
    critic_hidden: int = 300
    """MPO: width of the critic's 2 hidden layers (thesis 4.5.6: Q 3 x 300)."""
    mpo_epsilon: float = 0.1
    """MPO: the E-step's KL bound ε."""
    mpo_epsilon_mean: float = 0.01
    """MPO: the M-step's bound ε_μ on the mean's KL (summed over the action's entries)."""
    mpo_epsilon_std: float = 1e-4
    """MPO: the M-step's bound ε_Σ on the standard deviation's KL."""
    mpo_samples: int = 20
    """MPO: actions sampled per state in the E-step."""
    mpo_retrace_lambda: float = 1.0
    """MPO: the Retrace traces' λ."""
    mpo_dual_learning_rate: float = 1e-2
    """MPO: Adam's learning rate for the temperature and the multipliers."""

    @property
    def sequence_length(self) -> int:
        return self.history + self.model_horizon

    def __post_init__(self):
        if self.pixels and (self.image_size < 8 or self.image_size & (self.image_size - 1)):
            raise ValueError(f"image_size must be a power of two >= 8, not {self.image_size}")
        if self.history < 1 or self.model_horizon < 1 or self.policy_horizon < 0:
            raise ValueError("need history >= 1, model_horizon >= 1 and policy_horizon >= 0")
        if self.agent not in AGENTS:
            raise ValueError(f"agent must be one of {', '.join(AGENTS)}, not {self.agent!r}")


PRESETS = {
    "paper": IVGConfig(decoder_width=64),
    "cpu": IVGConfig(
        image_size=32,
        conv_width=16,
        proprio_hidden=64,
        encoder_hidden=128,
        latent_size=64,
        transition_hidden=128,
        decoder_width=16,
        decoder_hidden=128,
        head_hidden=128,
        policy_hidden=128,
        decoded_frames=2,
        learning_rate=3e-4,
        batch_size=16,
    ),
}
"""`paper`: the thesis's sizes (64 x 64 images, lr 5e-5, batch 32); `cpu`: slimmer widths,
32 x 32 images, 2 decoded frames, a larger learning rate and batch 16 (what each costs:
in time, scripts/bench.py --sections ivg; in learning, scripts/ivg_reductions.py)."""


def mlp(
    sizes: list[int], layer_norm_first: bool = False, final_scale: float = 1.0
) -> nn.Sequential:
    """Linear layers with ELU between them (none after the last); LayerNorm after the first
    linear layer if asked; the last layer's initial weights scaled by `final_scale`."""
    layers: list[nn.Module] = []
    for k, (a, b) in enumerate(zip(sizes[:-1], sizes[1:], strict=True)):
        layers.append(nn.Linear(a, b))
        if k < len(sizes) - 2:
            if k == 0 and layer_norm_first:
                layers.append(nn.LayerNorm(b))
            layers.append(nn.ELU())
    last = layers[-1]
    with torch.no_grad():
        last.weight.mul_(final_scale)
        last.bias.mul_(final_scale)
    return nn.Sequential(*layers)


class ResidualDown(nn.Module):
    """conv 3x3 stride 2 -> ELU -> conv 3x3, plus a 1x1 stride-2 projection of the input."""

    def __init__(self, channels_in: int, channels_out: int):
        super().__init__()
        self.conv1 = nn.Conv2d(channels_in, channels_out, 3, stride=2, padding=1)
        self.conv2 = nn.Conv2d(channels_out, channels_out, 3, padding=1)
        self.skip = nn.Conv2d(channels_in, channels_out, 1, stride=2)

    def forward(self, x):
        return F.elu(self.skip(x) + self.conv2(F.elu(self.conv1(x))))


class ImageEncoder(nn.Module):
    """(.., 6, S, S) in [0, 1] -> (.., C): conv, 3 strided residual blocks, average pool."""

    def __init__(self, width: int):
        super().__init__()
        widths = [width, width, 2 * width, 2 * width]
        self.stem = nn.Conv2d(6, width, 3, padding=1)
        self.blocks = nn.Sequential(
            *(ResidualDown(a, b) for a, b in zip(widths[:-1], widths[1:], strict=True))
        )
        self.output_size = widths[-1]

    def forward(self, images):
        lead = images.shape[:-3]
        x = images.reshape(-1, *images.shape[-3:])
        x = self.blocks(F.elu(self.stem(x))).mean(dim=(-2, -1))
        return x.reshape(*lead, -1)


class AdditiveUpsample(nn.Module):
    """x2 bilinear upsampling whose channels are summed in pairs (bilinear additive
    upsampling), then a 3x3 conv added as a residual."""

    def __init__(self, channels: int):
        super().__init__()
        self.conv = nn.Conv2d(channels // 2, channels // 2, 3, padding=1)

    def forward(self, x):
        x = F.interpolate(x, scale_factor=2, mode="bilinear", align_corners=False)
        b, c, h, w = x.shape
        x = x.reshape(b, c // 2, 2, h, w).sum(2)
        return x + F.elu(self.conv(x))


class ImageDecoder(nn.Module):
    """(.., latent) -> (.., 6, S, S) logits: linear to C x 8 x 8, log2(S/8) additive
    upsamplings (C halves each time), 1x1 conv to 6 channels. BCE on logits = the sigmoid
    output's loss."""

    def __init__(self, latent: int, width: int, image_size: int):
        super().__init__()
        steps = int(math.log2(image_size // 8))
        width = max(width, 2**steps)
        self.width = width
        self.seed = nn.Linear(latent, width * 64)
        self.ups = nn.Sequential(*(AdditiveUpsample(width // 2**k) for k in range(steps)))
        self.out = nn.Conv2d(width // 2**steps, 6, 1)

    def forward(self, latent):
        lead = latent.shape[:-1]
        x = F.elu(self.seed(latent.reshape(-1, latent.shape[-1]))).reshape(-1, self.width, 8, 8)
        x = self.out(self.ups(x))
        return x.reshape(*lead, *x.shape[-3:])


class Encoder(nn.Module):
    """Recurrent encoder: per step, image features (pixel agents) or object features (state
    agents, 2-layer MLP) and proprioception (2-layer MLP) -> 3-layer MLP -> LSTM cell; the
    latent h is the LSTM's output (in (-1, 1))."""

    def __init__(self, config: IVGConfig):
        super().__init__()
        c = config
        self.image = ImageEncoder(c.conv_width) if c.pixels else None
        self.features = (
            None if c.pixels else mlp([c.feature_size, c.proprio_hidden, c.proprio_hidden])
        )
        self.proprio = mlp([PROPRIO_SIZE, c.proprio_hidden, c.proprio_hidden])
        other = self.image.output_size if c.pixels else c.proprio_hidden
        self.trunk = mlp([other + c.proprio_hidden] + [c.encoder_hidden] * 3)
        self.lstm = nn.LSTMCell(c.encoder_hidden, c.latent_size)
        self.latent_size, self.embedding_size = c.latent_size, c.encoder_hidden

    def embed(self, observation: dict) -> torch.Tensor:
        """Per-step embedding (.., encoder_hidden) of observations with any leading shape."""
        other = (
            self.image(observation["images"])
            if self.image is not None
            else self.features(observation["features"])
        )
        return F.elu(self.trunk(torch.cat([other, self.proprio(observation["proprio"])], -1)))

    def initial_state(self, batch: int, device=None) -> tuple[torch.Tensor, torch.Tensor]:
        zeros = torch.zeros(batch, self.latent_size, device=device)
        return zeros, zeros.clone()

    def step(self, embedding, state):
        """One LSTM step: (B, E), ((B, D), (B, D)) -> new (h, c)."""
        return self.lstm(embedding, state)

    def window_latent(self, embeddings) -> torch.Tensor:
        """The latent (B, D) after the LSTM reads `embeddings` (a sequence of (B, E), oldest
        first) from a zero state: how actors and the policy system encode their last H
        observations."""
        state = self.initial_state(embeddings[0].shape[0], embeddings[0].device)
        for embedding in embeddings:
            state = self.step(embedding, state)
        return state[0]

    def forward(self, observations: dict, state=None) -> tuple[torch.Tensor, tuple]:
        """Latents (B, L, D) of every prefix o^{1:t}, and the final LSTM state."""
        embedding = self.embed(observations)
        batch, length = embedding.shape[:2]
        state = state or self.initial_state(batch, embedding.device)
        latents = []
        for t in range(length):
            state = self.step(embedding[:, t], state)
            latents.append(state[0])
        return torch.stack(latents, 1), state


class Transition(nn.Module):
    """h' = h + w * tanh(MLP([h, a])): a tanh-bounded, linearly scaled residual delta (w a
    learned per-dimension scale, initially 0.1)."""

    def __init__(self, config: IVGConfig):
        super().__init__()
        c = config
        self.net = mlp(
            [c.latent_size + ACTION_SIZE, c.transition_hidden, c.transition_hidden, c.latent_size]
        )
        self.scale = nn.Parameter(torch.full((c.latent_size,), 0.1))

    def forward(self, latent, action):
        return latent + self.scale * torch.tanh(self.net(torch.cat([latent, action], -1)))


class Decoder(nn.Module):
    """Latent -> reconstructions: proprioception (2-layer MLP), object features (state
    agents) or image logits (pixel agents)."""

    def __init__(self, config: IVGConfig):
        super().__init__()
        c = config
        self.proprio = mlp([c.latent_size, c.decoder_hidden, PROPRIO_SIZE])
        self.features = None if c.pixels else mlp([c.latent_size, c.decoder_hidden, c.feature_size])
        self.image = (
            ImageDecoder(c.latent_size, c.decoder_width, c.image_size) if c.pixels else None
        )

    def forward(self, latent, images: bool = True) -> dict:
        out = {"proprio": self.proprio(latent)}
        if self.features is not None:
            out["features"] = self.features(latent)
        if self.image is not None and images:
            out["image_logits"] = self.image(latent)
        return out


class Policy(nn.Module):
    """Gaussian pi(a | h, task) of latents of `inputs` entries (default: latent_size): a
    3-layer MLP (LayerNorm after the first layer) to mean and standard deviation; the last
    layer starts near zero (mean ~ 0, std ~ 1)."""

    def __init__(self, config: IVGConfig, inputs: int | None = None):
        super().__init__()
        c = config
        inputs = c.latent_size if inputs is None else inputs
        self.net = mlp(
            [inputs + task_size(c)] + [c.policy_hidden] * 2 + [2 * ACTION_SIZE],
            layer_norm_first=True,
            final_scale=1e-3,
        )
        self.min_std = c.min_std

    def forward(self, latent, task=None) -> torch.distributions.Normal:
        out = self.net(with_task(latent, task))
        mean, raw_std = out.chunk(2, -1)
        std = F.softplus(raw_std + 0.5413) + self.min_std  # softplus(0.5413) = 1
        return torch.distributions.Normal(mean, std)


def task_onehot(task, num_rewards: int) -> torch.Tensor | None:
    """(B, M) one-hot of the task index (B,), or None for single-task agents (M = 1)."""
    return None if num_rewards == 1 else F.one_hot(task, num_rewards).float()


def all_but_policy(model: nn.Module) -> list[nn.Parameter]:
    """An agent's parameters outside its `policy` module."""
    return [p for n, p in model.named_parameters() if not n.startswith("policy.")]


def own_rewards(batch: dict) -> torch.Tensor:
    """(B, L) each sequence's rewards on its own task's channel (of the batch's (B, L, M))."""
    rewards, task = batch["rewards"], batch["task"]
    return rewards.gather(-1, task[:, None, None].expand(-1, rewards.shape[1], 1))[..., 0]


def task_size(config: IVGConfig) -> int:
    return config.num_rewards if config.num_rewards > 1 else 0


def with_task(x, task_onehot):
    """x (B, [L,] D) with the task one-hot (B, M) appended to every entry (None: x)."""
    if task_onehot is None:
        return x
    while task_onehot.dim() < x.dim():
        task_onehot = task_onehot.unsqueeze(-2)
    return torch.cat([x, task_onehot.expand(*x.shape[:-1], -1)], -1)


class IVGModel(nn.Module):
    """Encoder, transition, decoder, reward r(h, a) (M channels), value V(h, task) and
    Q(h, a, task) heads (3-layer MLPs, LayerNorm after the first layer), and the policy."""

    def __init__(self, config: IVGConfig):
        super().__init__()
        c = self.config = config
        self.encoder = Encoder(c)
        self.transition = Transition(c)
        self.decoder = Decoder(c)
        heads = [c.head_hidden] * 2
        self.reward = mlp([c.latent_size + ACTION_SIZE, *heads, c.num_rewards], True)
        self.value = mlp([c.latent_size + task_size(c), *heads, 1], True)
        self.q = mlp([c.latent_size + ACTION_SIZE + task_size(c), *heads, 1], True)
        self.policy = Policy(c)

    def model_parameters(self) -> list[nn.Parameter]:
        """Everything but the policy (trained by the model loss)."""
        return all_but_policy(self)

    def task_onehot(self, task) -> torch.Tensor | None:
        return task_onehot(task, self.config.num_rewards)

    def v(self, latent, task_onehot):
        return self.value(with_task(latent, task_onehot)).squeeze(-1)

    def q_value(self, latent, action, task_onehot):
        return self.q(with_task(torch.cat([latent, action], -1), task_onehot)).squeeze(-1)


# ---------------------------------------------------------------------------- losses


def vtrace_targets(values, bootstrap, rewards, rhos, discount: float) -> torch.Tensor:
    """V-trace targets (Espeholt et al. 2018; thesis eq. 4.13-4.14) with c_i = rho_i
    (already clipped): v_t = V_t + sum_{i>=t} gamma^{i-t} (prod_{j<i} rho_j) delta_i,
    delta_i = rho_i (r_i + gamma V_{i+1} - V_i). values, rewards, rhos: (B, T); bootstrap
    V_T: (B,). On-policy (rho = 1) this is the n-step return to the sequence end."""
    next_values = torch.cat([values[:, 1:], bootstrap[:, None]], 1)
    deltas = rhos * (rewards + discount * next_values - values)
    correction = torch.zeros_like(bootstrap)
    out = []
    for t in reversed(range(values.shape[1])):
        correction = deltas[:, t] + discount * rhos[:, t] * correction
        out.append(values[:, t] + correction)
    return torch.stack(out[::-1], 1)


def kl_penalty(policy_dist, action) -> torch.Tensor:
    """Sample estimate of KL(pi || N(0, I)): log pi(a) - log p(a), summed over action dims."""
    prior = torch.distributions.Normal(torch.zeros_like(action), torch.ones_like(action))
    return (policy_dist.log_prob(action) - prior.log_prob(action)).sum(-1)


def imagined_value(
    latent,
    task_onehot,
    policy,
    transition,
    reward_fn,
    value_fn,
    horizon: int,
    discount: float,
    kl_weight: float,
    noise=None,
) -> torch.Tensor:
    """The policy objective of eq. 4.24 for start latents (B, D): the mean over n = 1..N of
    the n-step imagined values sum_{k<n} gamma^k r_KL(h_k, a_k) + gamma^n V(h_n), with
    a_k = mu(h_k) + sigma(h_k) eps_k (reparameterized; `noise` (N, B, 5) fixes eps),
    h_{k+1} = transition(h_k, a_k) and r_KL = r - lambda KL. Returns (B,)."""
    total = torch.zeros(latent.shape[0], device=latent.device)
    ret = torch.zeros_like(total)
    h = latent
    for k in range(horizon):
        dist = policy(h, task_onehot)
        eps = torch.randn_like(dist.mean) if noise is None else noise[k]
        action = dist.mean + dist.stddev * eps
        ret = ret + discount**k * (reward_fn(h, action) - kl_weight * kl_penalty(dist, action))
        h = transition(h, action)
        total = total + ret + discount ** (k + 1) * value_fn(h)
    return total / horizon


def random_batch(config: IVGConfig, batch: int = 4, seed: int = 0) -> dict:
    """Random data of a batch's shapes (module doc), for tests and timings."""
    g = torch.Generator().manual_seed(seed)
    L = config.sequence_length
    obs = {
        "proprio": torch.randn(batch, L, 17, generator=g),
        "features": torch.randn(batch, L, config.feature_size, generator=g),
    }
    if config.pixels:
        obs["images"] = torch.rand(batch, L, 6, config.image_size, config.image_size, generator=g)
    return {
        "observations": obs,
        "actions": torch.randn(batch, L, 5, generator=g),
        "rewards": torch.rand(batch, L, config.num_rewards, generator=g),
        "behaviour_log_prob": torch.full((batch, L), -5.0),
        "task": torch.randint(config.num_rewards, (batch,), generator=g),
    }


def open_loop(model: IVGModel, latents: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
    """The model's open-loop rollout from the encoded h^H with the true actions a^H..a^{H+N-1}:
    the predicted latents h^H .. h^{H+N}, (B, N + 1, D), from encoder latents (B, L, D)."""
    H, N = model.config.history, model.config.model_horizon
    predicted = [latents[:, H - 1]]
    for t in range(H - 1, H - 1 + N):
        predicted.append(model.transition(predicted[-1], actions[:, t]))
    return torch.stack(predicted, 1)


@torch.no_grad()
def prediction_errors(model: IVGModel, batch: dict, image_size: int | None = None) -> dict:
    """Held-out errors of the open-loop rollout (open_loop) against what happened, per
    predicted step averaged over the batch: `reward` (squared error summed over the M
    channels, steps H..H+N-1), `proprio` (summed over its 17 values, steps H..H+N) and, for
    a pixel model, `image` (mean squared error of the decoded probabilities in [0, 1] over
    every predicted frame, whatever `decoded_frames` says) and `image_imagined` (frames
    H+1..H+N only), both average-pooled to `image_size` (default: the model's) so that
    models of different resolutions are compared on the same pixels."""
    c = model.config
    H, N = c.history, c.model_horizon
    obs, actions = batch["observations"], batch["actions"]
    predicted = open_loop(model, model.encoder(obs)[0], actions)
    steps, seen = slice(H - 1, H - 1 + N), slice(H - 1, H + N)
    reward = model.reward(torch.cat([predicted[:, :-1], actions[:, steps]], -1))
    out = {
        "reward": float((reward - batch["rewards"][:, steps]).pow(2).sum(-1).mean()),
        "proprio": float(
            (model.decoder(predicted, images=False)["proprio"] - obs["proprio"][:, seen])
            .pow(2)
            .sum(-1)
            .mean()
        ),
    }
    if c.pixels:
        size = image_size or c.image_size
        probabilities = pool_images(torch.sigmoid(model.decoder.image(predicted)), size)
        error = (probabilities - pool_images(obs["images"][:, seen], size)).pow(2)
        out["image"] = float(error.mean())
        out["image_imagined"] = float(error[:, 1:].mean())
    return out


def pool_images(images: torch.Tensor, size: int) -> torch.Tensor:
    """(..., C, S, S) images average-pooled to (..., C, size, size); S a multiple of size."""
    side = images.shape[-1]
    if side % size:
        raise ValueError(f"cannot pool {side} x {side} images to {size} x {size}")
    if side == size:
        return images
    lead = images.shape[:-3]
    pooled = F.avg_pool2d(images.reshape(-1, *images.shape[-3:]), side // size)
    return pooled.reshape(*lead, *pooled.shape[-3:])


def losses(model: IVGModel, target: IVGModel, batch: dict) -> dict[str, torch.Tensor]:
    """Model loss (eq. 4.7-4.11 with V-trace targets from `target`) and policy loss
    (eq. 4.24, or SVG(0)'s -Q when policy_horizon = 0) for one batch (see module doc).
    Returns the two losses to minimise, `model` and `policy`, and their parts (detached)."""
    c = model.config
    H, N = c.history, c.model_horizon
    obs = batch["observations"]
    actions, rewards = batch["actions"], batch["rewards"]
    task = model.task_onehot(batch["task"])
    task_index = batch["task"]
    # Encoder latents h^1..h^L of every prefix (online), and the target network's.
    latents, _ = model.encoder(obs)
    with torch.no_grad():
        target_latents, _ = target.encoder(obs)
        target_values = target.v(target_latents, task)
        # Importance weights and the KL-regularised reward under the current policy.
        dist = model.policy(target_latents, task)
        policy_std = dist.stddev.mean()  # the exploration left, in action units
        log_pi = dist.log_prob(actions).sum(-1)
        rhos = torch.clamp(torch.exp(log_pi - batch["behaviour_log_prob"]), max=c.rho_clip)
        reg_rewards = own_rewards(batch) - c.kl_weight * kl_penalty(dist, actions)
        steps = slice(H - 1, H - 1 + N)  # t = H .. H+N-1 (0-based H-1 .. L-2)
        targets = vtrace_targets(
            target_values[:, steps],
            target_values[:, H - 1 + N],
            reg_rewards[:, steps],
            rhos[:, steps],
            c.discount,
        )
        next_targets = torch.cat([targets[:, 1:], target_values[:, -1:]], 1)
        q_targets = reg_rewards[:, steps] + c.discount * next_targets
    predicted = open_loop(model, latents, actions)
    seen = slice(H - 1, H + N)
    recon = model.decoder(predicted, images=False)
    parts = {
        "proprio": F.mse_loss(recon["proprio"], obs["proprio"][:, seen], reduction="none")
        .sum(-1)
        .mean()
    }
    if "features" in recon:
        parts["features"] = (
            F.mse_loss(recon["features"], obs["features"][:, seen], reduction="none").sum(-1).mean()
        )
    frames = N + 1 if c.decoded_frames is None else min(c.decoded_frames, N + 1)
    if c.pixels and frames > 0:
        logits = model.decoder.image(predicted[:, :frames])
        # Per-pixel mean BCE (a sum over 6 S^2 pixels would outweigh every other term).
        parts["image"] = F.binary_cross_entropy_with_logits(
            logits, obs["images"][:, H - 1 : H - 1 + frames], reduction="none"
        ).mean()
    parts["consistency"] = (predicted[:, 1:] - latents[:, H:]).pow(2).sum(-1).mean()
    at = predicted[:, :-1]
    parts["reward"] = (
        (model.reward(torch.cat([at, actions[:, steps]], -1)) - rewards[:, steps])
        .pow(2)
        .sum(-1)
        .mean()
    )
    parts["value"] = (model.v(at, task) - targets).pow(2).mean()
    parts["q"] = (
        (model.q_value(latents[:, steps], actions[:, steps], task) - q_targets).pow(2).mean()
    )
    model_loss = (
        sum(parts[k] for k in ("proprio", "features", "image") if k in parts)
        + c.consistency_weight * parts["consistency"]
        + c.reward_weight * parts["reward"]
        + c.value_weight * (parts["value"] + parts["q"])
    )
    # Policy: from every encoded latent with a full history, h^H .. h^L (no gradient into
    # the encoder), imagined through the model (whose parameters the policy loss leaves).
    starts = latents[:, H - 1 :].detach().reshape(-1, latents.shape[-1])
    per_sequence = latents.shape[1] - H + 1
    start_index = task_index[:, None].expand(-1, per_sequence).reshape(-1)
    start_task = model.task_onehot(start_index)
    if c.policy_horizon == 0:
        dist = model.policy(starts, start_task)
        action = dist.rsample()
        objective = model.q_value(starts, action, start_task) - c.kl_weight * kl_penalty(
            dist, action
        )
    else:
        objective = imagined_value(
            starts,
            start_task,
            model.policy,
            model.transition,
            lambda h, a: model.reward(torch.cat([h, a], -1)).gather(-1, start_index[:, None])[:, 0],
            lambda h: model.v(h, start_task),
            c.policy_horizon,
            c.discount,
            c.kl_weight,
        )
    policy_loss = -objective.mean()
    parts = {k: v.detach() for k, v in parts.items()}
    parts["objective"] = objective.mean().detach()
    parts["rho"] = rhos[:, steps].mean()
    parts["policy_std"] = policy_std
    return {"model": model_loss, "policy": policy_loss, **parts}
