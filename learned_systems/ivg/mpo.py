"""Maximum a-posteriori Policy Optimisation (MPO; Abdolmaleki et al. 2018), the model-free
baseline of thesis 4.6 (MPO on pixels, MPO-State on proprioception and object features),
as plain nn.Modules and functions (no Drake, no processes: the same actors, replay, run
folder and policy system as IVG run it, see learned_systems.ivg.training).

One update on a batch of replayed sequences (shapes as in learned_systems.ivg.model):
- Critic: Q(h, a) regressed on Retrace targets (Munos et al. 2016) from the target
  networks, with traces c = λ min(1, π_target(a|h) / μ(a|h)) against the behaviour
  policy μ that acted.
- E-step: N actions sampled per state from the target policy and weighted by
  softmax(Q_target / η); the temperature η minimises the dual
  g(η) = η ε + η E_s log (1/N) Σ_j exp(Q_sj / η), so that the weights stay within a
  KL of ε of the sampling policy.
- M-step: the policy fitted to the weighted samples by maximum likelihood, the mean and
  the standard deviation each fitted with the other held at the target policy's
  (decoupled), under KL bounds ε_μ and ε_Σ enforced by Lagrange multipliers α_μ, α_Σ,
  learned by gradient descent on α (ε − KL).
The encoder (pixels: IVG's recurrent encoder; state: the observation itself) learns from
the critic loss only; the policy reads its latents without a gradient into it.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import nn

from learned_systems.ivg.model import (
    ACTION_SIZE,
    PROPRIO_SIZE,
    Encoder,
    IVGConfig,
    Policy,
    all_but_policy,
    mlp,
    own_rewards,
    task_onehot,
    task_size,
    with_task,
)

INVERSE_SOFTPLUS_ONE = math.log(math.e - 1.0)
"""softplus⁻¹(1): a dual variable's raw parameter that starts it at 1."""


class StateEncoder(nn.Module):
    """MPO-State's "encoder": the latent is the observation itself, object features then
    proprioception (F + 17), with the interface of IVG's Encoder (the actors' Acting and
    the policy system read it alike; the last observation is the state)."""

    def __init__(self, config: IVGConfig):
        super().__init__()
        self.latent_size = self.embedding_size = config.feature_size + PROPRIO_SIZE

    def embed(self, observation: dict) -> torch.Tensor:
        return torch.cat([observation["features"], observation["proprio"]], -1)

    def window_latent(self, embeddings) -> torch.Tensor:
        return embeddings[-1]

    def forward(self, observations: dict, state=None) -> tuple[torch.Tensor, None]:
        return self.embed(observations), None


class MPOModel(nn.Module):
    """The encoder, the Gaussian policy π(a | h, task) and the critic Q(h, a, task): on
    pixels, IVG's encoder in front of both; from state (MPO-State, thesis 4.5.6), the
    policy and critic MLPs (ELU, LayerNorm after the first layer) on the observation."""

    def __init__(self, config: IVGConfig):
        super().__init__()
        c = self.config = config
        self.encoder = Encoder(c) if c.pixels else StateEncoder(c)
        latent = self.encoder.latent_size
        self.policy = Policy(c, latent)
        self.q = mlp([latent + ACTION_SIZE + task_size(c), *[c.critic_hidden] * 2, 1], True)

    def task_onehot(self, task) -> torch.Tensor | None:
        return task_onehot(task, self.config.num_rewards)

    def q_value(self, latent, action, task_onehot):
        return self.q(with_task(torch.cat([latent, action], -1), task_onehot)).squeeze(-1)

    def critic_parameters(self) -> list[nn.Parameter]:
        """The critic and the encoder (trained by the critic loss)."""
        return all_but_policy(self)


class MPODuals(nn.Module):
    """The temperature η and the multipliers α_μ, α_Σ, each softplus of a raw parameter
    (so positive), starting at 1, 1 and 10."""

    def __init__(self):
        super().__init__()
        self.raw_temperature = nn.Parameter(torch.tensor(INVERSE_SOFTPLUS_ONE))
        self.raw_alpha_mean = nn.Parameter(torch.tensor(INVERSE_SOFTPLUS_ONE))
        self.raw_alpha_std = nn.Parameter(torch.tensor(10.0))

    def temperature(self) -> torch.Tensor:
        return F.softplus(self.raw_temperature) + 1e-8

    def alphas(self) -> tuple[torch.Tensor, torch.Tensor]:
        return F.softplus(self.raw_alpha_mean), F.softplus(self.raw_alpha_std)


def estep_weights(q_values: torch.Tensor, temperature) -> torch.Tensor:
    """The E-step's weights of N sampled actions, softmax(Q / η) over the samples (dim 0
    of q_values (N, ...))."""
    return torch.softmax(q_values / temperature, dim=0)


def temperature_dual(q_values: torch.Tensor, temperature, epsilon: float) -> torch.Tensor:
    """g(η) = η ε + η mean over states of log mean_j exp(Q_j / η), for Q (N, S); its
    minimiser makes KL(softmax(Q/η) ‖ uniform) = ε at every state (one η for all)."""
    samples = q_values.shape[0]
    log_mean = torch.logsumexp(q_values / temperature, dim=0) - math.log(samples)
    return temperature * epsilon + temperature * log_mean.mean()


def retrace_targets(q_taken, values, rewards, traces, discount: float) -> torch.Tensor:
    """Retrace targets (B, T − 1) for the first T − 1 steps of sequences of T:
    Q_ret(t) = r_t + γ (V(s_{t+1}) + c_{t+1} (Q_ret(t+1) − Q(s_{t+1}, a_{t+1}))), ending
    with Q_ret(T − 2) = r_{T−2} + γ V(s_{T−1}). q_taken, values, traces (B, T): the
    target critic at the actions taken, its expectation under the target policy, and the
    traces; rewards (B, T − 1). With c = 1 and Q = V this is the n-step return to the
    sequence end; with c = 0, one-step TD."""
    steps = q_taken.shape[1] - 1
    target = rewards[:, -1] + discount * values[:, -1]
    out = [target]
    for t in reversed(range(steps - 1)):
        correction = traces[:, t + 1] * (target - q_taken[:, t + 1])
        target = rewards[:, t] + discount * (values[:, t + 1] + correction)
        out.append(target)
    return torch.stack(out[::-1], 1)


def decoupled_policy_loss(
    policy: nn.Module,
    latents: torch.Tensor,
    task,
    old: torch.distributions.Normal,
    samples: torch.Tensor,
    weights: torch.Tensor,
    duals: MPODuals,
    epsilon_mean: float,
    epsilon_std: float,
) -> dict[str, torch.Tensor]:
    """The M-step: the weighted log-likelihood of the samples (N, S, A) under the online
    policy's mean with the old standard deviation, plus under the old mean with the
    online standard deviation, penalised by α_μ KL_μ + α_Σ KL_Σ (α without gradient);
    and the multipliers' loss α_μ (ε_μ − KL_μ) + α_Σ (ε_Σ − KL_Σ) (KL without gradient).
    Returns "policy", "alpha" and the parts (KLs, multipliers)."""
    online = policy(latents, task)
    fixed_std = torch.distributions.Normal(online.mean, old.stddev)
    fixed_mean = torch.distributions.Normal(old.mean, online.stddev)
    log_likelihood = fixed_std.log_prob(samples).sum(-1) + fixed_mean.log_prob(samples).sum(-1)
    fit = -(weights * log_likelihood).sum(0).mean()
    kl = torch.distributions.kl_divergence
    kl_mean = kl(old, fixed_std).sum(-1).mean()  # KL(old ‖ new mean, old std), over the action
    kl_std = kl(old, fixed_mean).sum(-1).mean()  # KL(old ‖ old mean, new std)
    alpha_mean, alpha_std = duals.alphas()
    return {
        "policy": fit + alpha_mean.detach() * kl_mean + alpha_std.detach() * kl_std,
        "alpha": alpha_mean * (epsilon_mean - kl_mean.detach())
        + alpha_std * (epsilon_std - kl_std.detach()),
        "kl_mean": kl_mean.detach(),
        "kl_std": kl_std.detach(),
        "alpha_mean": alpha_mean.detach(),
        "alpha_std": alpha_std.detach(),
    }


def losses(
    model: MPOModel, target: MPOModel, duals: MPODuals, batch: dict
) -> dict[str, torch.Tensor]:
    """The critic loss, the policy loss and the duals' loss of one batch (module doc), and
    their parts (detached)."""
    c = model.config
    obs, actions = batch["observations"], batch["actions"]
    task = model.task_onehot(batch["task"])
    own = own_rewards(batch)
    latents, _ = model.encoder(obs)
    with torch.no_grad():
        target_latents, _ = target.encoder(obs)
        old = target.policy(target_latents, task)
        samples = old.sample((c.mpo_samples,))  # (N, B, L, A)
        sampled_q = target.q_value(
            target_latents.expand(c.mpo_samples, *target_latents.shape),
            samples,
            None if task is None else task.expand(c.mpo_samples, *task.shape),
        )
        log_pi = old.log_prob(actions).sum(-1)
        traces = c.mpo_retrace_lambda * torch.exp(log_pi - batch["behaviour_log_prob"]).clamp(
            max=1.0
        )
        targets = retrace_targets(
            target.q_value(target_latents, actions, task),
            sampled_q.mean(0),
            own[:, :-1],
            traces,
            c.discount,
        )
    critic = (model.q_value(latents[:, :-1], actions[:, :-1], task) - targets).pow(2).mean()
    temperature = duals.temperature()
    flat_q = sampled_q.flatten(1)  # (N, B L)
    dual = temperature_dual(flat_q, temperature, c.mpo_epsilon)
    weights = estep_weights(flat_q, temperature.detach())
    size = latents.shape[-1]
    flat_task = None if task is None else task[:, None].expand(-1, latents.shape[1], -1)
    m_step = decoupled_policy_loss(
        model.policy,
        latents.detach().reshape(-1, size),
        None if flat_task is None else flat_task.reshape(-1, flat_task.shape[-1]),
        torch.distributions.Normal(
            old.mean.reshape(-1, ACTION_SIZE), old.stddev.reshape(-1, ACTION_SIZE)
        ),
        samples.reshape(c.mpo_samples, -1, ACTION_SIZE),
        weights,
        duals,
        c.mpo_epsilon_mean,
        c.mpo_epsilon_std,
    )
    return {
        "critic": critic,
        "policy": m_step["policy"],
        "duals": dual + m_step["alpha"],
        "q": critic.detach(),
        "temperature": temperature.detach(),
        "kl_mean": m_step["kl_mean"],
        "kl_std": m_step["kl_std"],
        "alpha_mean": m_step["alpha_mean"],
        "alpha_std": m_step["alpha_std"],
        "objective": sampled_q.mean().detach(),
        "rho": traces.mean(),
        "policy_std": old.stddev.mean(),
    }
