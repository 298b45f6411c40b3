"""Model-Predictive Path Integral control (Williams et al.; thesis 3.7), pure torch.

Each call samples `samples` control sequences around the nominal one, scores them with
a rollout function (any model: a learned transition batched in torch, or a simulator),
and moves the nominal sequence to the cost-weighted mean of the samples:

    U_k = clip(U + eps_k),  eps_k ~ N(0, sigma^2),  k = 1..samples  (eps_1 = 0)
    w_k = exp(-(S_k - min S) / temperature) / sum(...)   (temperature: fixed, or chosen
                                                        for an effective sample size)
    U  <- sum_k w_k U_k;  apply U[0], shift U one step.

A rollout function maps (state, controls (samples, horizon, m)) to costs (samples,).
`batched_rollout` builds one from a batched dynamics model and a running cost.
"""

from __future__ import annotations

import dataclasses as dc
from collections.abc import Callable

import torch

RolloutCost = Callable[[torch.Tensor, torch.Tensor], torch.Tensor]


@dc.dataclass
class MPPIConfig:
    samples: int = 1000
    """Control sequences sampled per command."""
    horizon: int = 20
    """Steps each sampled sequence looks ahead."""
    temperature: float = 1.0
    """λ: lower is greedier (weights concentrate on the best samples)."""
    noise_sigma: float = 1.0
    """Standard deviation of the exploration noise, in control units."""
    control_min: float = -1.0
    control_max: float = 1.0
    normalize_costs: bool = False
    """Divide the costs' spread out of the weights (S - min S) / (max S - min S), so that
    the temperature is a fraction of the spread: for models whose cost scale is unknown
    (a learned pose space)."""

    effective_fraction: float | None = None
    """When set, each command picks its temperature so that the weights' effective sample
    size (sum w)^2 / sum w^2 is this fraction of the samples (`temperature` is then
    unused): a rule free of the costs' scale and of their outliers, which
    `normalize_costs` is not (its spread is set by the worst sample)."""

    def __post_init__(self):
        if self.samples < 1 or self.horizon < 1:
            raise ValueError("samples and horizon must be at least 1")
        if self.temperature <= 0 or self.noise_sigma <= 0:
            raise ValueError("temperature and noise_sigma must be positive")
        if self.control_min >= self.control_max:
            raise ValueError("control_min must be below control_max")
        if self.effective_fraction is not None and not 0 < self.effective_fraction <= 1:
            raise ValueError(f"effective_fraction must be in (0, 1], not {self.effective_fraction}")


class MPPI:
    """MPPI over `control_dim` controls with a rollout cost function (see module doc)."""

    def __init__(
        self,
        rollout_cost: RolloutCost,
        control_dim: int,
        config: MPPIConfig | None = None,
        device: str | torch.device = "cpu",
        seed: int = 0,
    ):
        self.rollout_cost = rollout_cost
        self.config = config or MPPIConfig()
        self.control_dim = control_dim
        self.device = torch.device(device)
        self.generator = torch.Generator(device=self.device).manual_seed(seed)
        self.reset()

    def reset(self) -> None:
        """Forgets the nominal sequence (all zeros)."""
        shape = (self.config.horizon, self.control_dim)
        self.nominal = torch.zeros(shape, device=self.device)
        self.last_costs: torch.Tensor | None = None
        self.last_temperature: float | None = None

    @torch.no_grad()
    def command(self, state: torch.Tensor) -> torch.Tensor:
        """The control (control_dim,) to apply now; advances the nominal sequence."""
        c = self.config
        controls = torch.randn(
            (c.samples, c.horizon, self.control_dim), generator=self.generator, device=self.device
        )
        controls.mul_(c.noise_sigma)
        controls[0] = 0.0  # the nominal sequence itself competes, so a good plan is kept
        controls.add_(self.nominal).clamp_(c.control_min, c.control_max)
        costs = self.rollout_cost(state.to(self.device), controls)
        if costs.shape != (c.samples,):
            raise ValueError(
                f"the rollout cost must return ({c.samples},), not {tuple(costs.shape)}"
            )
        finite = torch.isfinite(costs)
        if not finite.all():
            if not finite.any():
                raise FloatingPointError("every MPPI rollout cost is non-finite")
            costs = torch.where(finite, costs, costs[finite].max())
        excess = costs - costs.min()
        if c.normalize_costs:
            excess = excess / excess.max().clamp_min(1e-12)
        temperature = c.temperature
        if c.effective_fraction is not None:
            temperature = effective_sample_temperature(excess, c.effective_fraction * c.samples)
        self.last_temperature = temperature
        weights = torch.softmax(-excess / temperature, dim=0)
        # the weighted mean of the samples, inside the bounds
        self.nominal = (weights @ controls.view(c.samples, -1)).view(self.nominal.shape)
        self.last_costs = costs
        action = self.nominal[0].clone()
        self.nominal = torch.cat([self.nominal[1:], self.nominal[-1:]], dim=0)
        return action


def batched_rollout(
    dynamics: Callable[[torch.Tensor, torch.Tensor], torch.Tensor],
    running_cost: Callable[[torch.Tensor, torch.Tensor], torch.Tensor],
    terminal_cost: Callable[[torch.Tensor], torch.Tensor] | None = None,
    chunk: int = 32768,
) -> RolloutCost:
    """A rollout cost from a batched model: dynamics(states (N, n), controls (N, m)) ->
    next states (N, n) (it may update the states it returned in place; its first call of
    each chunk gets `state` broadcast to N rows, a stride-0 view that it must not write
    into), running_cost(states, controls) -> (N,) summed over the horizon
    (evaluated on the state each control produces), plus terminal_cost(final states).
    The samples are rolled out `chunk` at a time, to bound the memory of large sample
    counts (20000 x 8 linear-transition rollouts on 2 CPU cores: 1.7x faster in one chunk
    than in chunks of 4096, whose per-operation overheads dominate; Recurrent ones within
    5%)."""

    def rollout(state: torch.Tensor, controls: torch.Tensor) -> torch.Tensor:
        costs = []
        for part in controls.split(chunk):
            steps = part.transpose(0, 1).contiguous()  # (horizon, N, m): a step's is contiguous
            states = state.expand(part.shape[0], *state.shape[-1:])
            total = torch.zeros(part.shape[0], device=controls.device)
            for step_controls in steps:
                states = dynamics(states, step_controls)
                total = total + running_cost(states, step_controls)
            if terminal_cost is not None:
                total = total + terminal_cost(states)
            costs.append(total)
        return torch.cat(costs)

    return rollout


def effective_sample_temperature(
    excess: torch.Tensor, target: float, iterations: int = 20
) -> float:
    """The temperature T at which the weights exp(-excess / T) of non-negative `excess`
    (samples,) have an effective sample size (sum w)^2 / sum w^2 of `target` (1 to the
    number of samples), by bisection on log T between 1e-12 and 1e3 times the largest
    excess (20 halvings: T within 0.01% of the answer, or at a bound)."""
    largest = excess.max()
    if largest <= 0:  # every sample alike: any temperature gives them equal weights
        return 1.0
    low, high = torch.log(largest * 1e-12), torch.log(largest * 1e3)
    log_target = torch.log(torch.tensor(float(target)))
    for _ in range(iterations):
        middle = 0.5 * (low + high)
        scaled = -excess / torch.exp(middle)
        log_ess = 2 * torch.logsumexp(scaled, 0) - torch.logsumexp(2 * scaled, 0)
        if log_ess < log_target:
            low = middle
        else:
            high = middle
    return float(torch.exp(0.5 * (low + high)))
