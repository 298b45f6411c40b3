"""MPO (learned_systems.ivg.mpo) against hand-computed cases: the E-step's weights, the
temperature's dual, the Gaussian KL, Retrace, and a tiny bandit solved by E- and M-steps."""

import math

import numpy as np
import pytest
import torch

from learned_systems.common.presets import preset
from learned_systems.ivg.model import PRESETS, random_batch
from learned_systems.ivg.mpo import (
    MPODuals,
    MPOModel,
    decoupled_policy_loss,
    estep_weights,
    losses,
    retrace_targets,
    temperature_dual,
)
from learned_systems.ivg.training import Acting


def test_estep_weights_are_a_softmax_of_q_over_the_temperature():
    q = torch.tensor([0.0, math.log(2.0), math.log(3.0)])[:, None]  # 3 samples, 1 state
    torch.testing.assert_close(estep_weights(q, 1.0)[:, 0], torch.tensor([1, 2, 3]) / 6.0)
    # a high temperature spreads the weights evenly; a low one picks the best sample
    torch.testing.assert_close(
        estep_weights(q, 1e4)[:, 0], torch.full((3,), 1 / 3), atol=1e-4, rtol=0
    )
    assert estep_weights(q, 1e-3)[2, 0] > 0.999


def test_the_temperature_that_minimises_the_dual_meets_the_kl_bound():
    """dg/dη = ε − mean_s KL(softmax(Q_s/η) ‖ uniform), so at the minimiser the weights'
    mean KL from the sampling distribution is ε."""
    torch.manual_seed(0)
    q = torch.randn(20, 3) * torch.tensor([1.0, 2.0, 0.5])
    epsilon = 0.1
    etas = torch.logspace(-2, 2, 4001)
    duals = torch.stack([temperature_dual(q, eta, epsilon) for eta in etas])
    eta = etas[duals.argmin()]
    weights = estep_weights(q, eta)
    kl = (weights * (weights * q.shape[0]).log()).sum(0)
    assert kl.mean().item() == pytest.approx(epsilon, abs=2e-3)


def test_the_m_steps_kls_are_the_closed_forms_summed_over_the_action():
    """Old policy N(0, 1); the new one's mean m and std s: KL_μ = Σ m²/2 (the std held at
    1), KL_Σ = Σ (log s + 1/(2 s²) − 1/2) (the mean held at 0)."""
    policy = FreeGaussian()
    with torch.no_grad():
        policy.mean.copy_(torch.tensor([0.1, -0.4, 0.0, 0.2, 0.3]))
        policy.raw_std.fill_(1.0)
    states = torch.zeros(3, 1)
    old = torch.distributions.Normal(torch.zeros(3, 5), torch.ones(3, 5))
    out = decoupled_policy_loss(
        policy, states, None, old, old.sample((4,)), torch.full((4, 3), 0.25), MPODuals(), 0, 0
    )
    std = torch.nn.functional.softplus(torch.tensor(1.0)) + 0.01
    torch.testing.assert_close(out["kl_mean"], (policy.mean.detach() ** 2 / 2).sum())
    torch.testing.assert_close(out["kl_std"], 5 * (std.log() + 1 / (2 * std**2) - 0.5))
    same = decoupled_policy_loss(
        FreeGaussian(),
        states,
        None,
        FreeGaussian()(states),
        old.sample((4,)),
        torch.full((4, 3), 0.25),
        MPODuals(),
        0,
        0,
    )
    assert same["kl_mean"] == 0 and same["kl_std"] == 0


def test_retrace_is_the_n_step_return_on_policy_and_one_step_td_without_traces():
    rewards = torch.tensor([[1.0, 2.0, 3.0]])  # T = 4 steps, 3 transitions
    constant = torch.full((1, 4), 5.0)  # Q = V = 5 everywhere
    gamma = 0.9
    on_policy = retrace_targets(constant, constant, rewards, torch.ones(1, 4), gamma)
    expected = [
        1 + gamma * 2 + gamma**2 * 3 + gamma**3 * 5,
        2 + gamma * 3 + gamma**2 * 5,
        3 + gamma * 5,
    ]
    torch.testing.assert_close(on_policy[0], torch.tensor(expected))
    values = torch.tensor([[0.0, 4.0, 6.0, 8.0]])
    no_traces = retrace_targets(constant, values, rewards, torch.zeros(1, 4), gamma)
    torch.testing.assert_close(no_traces[0], rewards[0] + gamma * values[0, 1:])
    # one trace of 0.5 at step 2, by hand: Q_ret(2) = 3 + 0.9 * 8; Q_ret(1) = 2 + 0.9 *
    # (6 + 0.5 (Q_ret(2) - 5)); Q_ret(0) = 1 + 0.9 * (4 + 0 * ...)
    traces = torch.tensor([[0.0, 0.0, 0.5, 0.0]])
    last = 3 + 0.9 * 8
    middle = 2 + 0.9 * (6 + 0.5 * (last - 5))
    torch.testing.assert_close(
        retrace_targets(constant, values, rewards, traces, gamma)[0],
        torch.tensor([1 + 0.9 * 4, middle, last]),
    )


class FreeGaussian(torch.nn.Module):
    """A state-independent Gaussian policy over the 5-D action."""

    def __init__(self):
        super().__init__()
        self.mean = torch.nn.Parameter(torch.zeros(5))
        self.raw_std = torch.nn.Parameter(torch.zeros(5))

    def forward(self, latents, task=None):
        shape = (latents.shape[0], 5)
        std = torch.nn.functional.softplus(self.raw_std) + 0.01
        return torch.distributions.Normal(self.mean.expand(shape), std.expand(shape))


def test_e_and_m_steps_solve_a_bandit_within_their_kl_bounds():
    """Reward −‖a − a*‖², known exactly (no critic): repeated E- and M-steps from N(0, 1)
    bring the mean to a* and shrink the spread, each step's KLs near their bounds."""
    torch.manual_seed(0)
    best = torch.tensor([0.5, -0.3, 0.2, 0.0, 0.7])
    policy, duals = FreeGaussian(), MPODuals()
    policy_opt = torch.optim.Adam(policy.parameters(), 1e-2)
    dual_opt = torch.optim.Adam(duals.parameters(), 1e-2)
    states = torch.zeros(16, 1)
    kls = []
    for _ in range(400):
        with torch.no_grad():
            old = policy(states)
            old = torch.distributions.Normal(old.mean.clone(), old.stddev.clone())
            samples = old.sample((32,))  # (N, S, A)
            q = -(samples - best).pow(2).sum(-1)
        temperature = duals.temperature()
        weights = estep_weights(q, temperature.detach())
        for _ in range(5):  # a few M-step iterations against the same old policy
            out = decoupled_policy_loss(
                policy, states, None, old, samples, weights, duals, 0.05, 1e-3
            )
            policy_opt.zero_grad()
            out["policy"].backward()
            policy_opt.step()
        dual_opt.zero_grad()
        (temperature_dual(q, temperature, 0.1) + out["alpha"]).backward()
        dual_opt.step()
        kls.append(float(out["kl_mean"]))
    final = policy(states)
    np.testing.assert_allclose(final.mean[0].detach().numpy(), best.numpy(), atol=0.05)
    assert final.stddev.max() < 0.3
    assert np.median(kls[-100:]) < 0.2  # the mean's steps stay near ε_μ = 0.05


def state_config(**overrides):
    return preset(PRESETS, "cpu", pixels=False, feature_size=32, agent="mpo", **overrides)


def test_the_losses_train_the_critic_and_the_policy_each_on_its_own_parameters():
    config = state_config(num_rewards=2)
    model, target, duals = MPOModel(config), MPOModel(config), MPODuals()
    target.load_state_dict(model.state_dict())
    out = losses(model, target, duals, random_batch(config, 4))
    policy_params = list(model.policy.parameters())
    assert all(
        g is None for g in torch.autograd.grad(out["critic"], policy_params, allow_unused=True)
    )
    assert all(
        g is None
        for g in torch.autograd.grad(out["policy"], model.critic_parameters(), allow_unused=True)
    )
    assert all(g is not None for g in torch.autograd.grad(out["policy"], policy_params))
    grads = torch.autograd.grad(out["duals"], list(duals.parameters()))
    assert all(torch.isfinite(g) for g in grads)
    # the same networks as target: the old policy is the online one, no KL yet
    assert out["kl_mean"] == 0 and out["kl_std"] == 0
    assert float(out["policy_std"]) == pytest.approx(1.0 + config.min_std, abs=0.01)


def test_an_mpo_state_agent_acts_on_its_last_observation():
    config = state_config()
    model = MPOModel(config)
    assert model.encoder.latent_size == 32 + 17
    acting = Acting(model, greedy=True)
    observation = {"proprio": np.zeros(17, np.float32), "features": np.ones(32, np.float32)}
    action, sample, log_prob = acting(observation)
    assert action.shape == (5,) and np.all(np.abs(action) <= 1) and np.isfinite(log_prob)
    with torch.no_grad():  # greedy: the policy's mean at that observation
        latent = torch.cat([torch.ones(1, 32), torch.zeros(1, 17)], -1)
        expected = model.policy(latent).mean[0].numpy()
    np.testing.assert_allclose(sample, expected, rtol=1e-6)
