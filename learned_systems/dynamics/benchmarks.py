"""The cart-pole MPPI's command rate per model (`scripts/bench.py`'s mppi section)."""

from __future__ import annotations

import time

import numpy as np

from learned_systems.common.presets import preset


def mppi_rates(repeats: int) -> dict[str, float]:
    """MPPI commands per second on the cart-pole: the simulator as the model at the
    thesis's 50 x 20 rollouts (and our 50 x 30), its exact step batched in torch
    (`ExactCartPole`, preset "exact": its temperature by effective sample size) at 20000 x 8
    and x 30, and Dynamics-Nets' transitions at
    20000 x 8 (the shipped Linear and Recurrent ones, and a Linear one with the 32-wide
    h_lin of an earlier shipped model, untrained: the time does not depend on the weights),
    the shipped Linear one also through its `forward` instead of
    `rollout_step`, and the Linear and Recurrent ones at the learned models' default
    20000 x 30 (preset "learned"). The settings take turns, one command each per round
    (this machine's speed drifts), and each rate is 1 / the median of `repeats` rounds
    after one to warm up."""
    import dataclasses as dc

    import torch

    from learned_systems.common.checkpoints import load_dynamics_net
    from learned_systems.dynamics.cartpole_control import (
        MPPI_PRESETS,
        CartPoleCost,
        ExactCartPole,
        SimulatorRollouts,
    )
    from learned_systems.dynamics.mppi import MPPI, batched_rollout
    from learned_systems.dynamics.networks import (
        SHIPPED_DYNAMICS_NET,
        SHIPPED_RECURRENT_DYNAMICS_NET,
        make_transition,
        pose_space_rollout,
    )

    commands = {}
    simulator = SimulatorRollouts(CartPoleCost())
    for horizon in (20, 30):
        config = preset(MPPI_PRESETS, "ground_truth", horizon=horizon)
        commands[f"simulator, 50 x {horizon}"] = (MPPI(simulator, 1, config), torch.zeros(4))
    exact = batched_rollout(ExactCartPole(), CartPoleCost())
    for horizon in (8, 30):
        config = preset(MPPI_PRESETS, "exact", horizon=horizon)
        label = f"exact model, {config.samples} x {horizon}"
        commands[label] = (MPPI(exact, 1, config), torch.zeros(4))
    shipped = load_dynamics_net(SHIPPED_DYNAMICS_NET).transition
    config = shipped.config
    pose_dim = config.pose_dim
    mppi_config = preset(MPPI_PRESETS, "ground_truth", samples=20000, horizon=8)
    transitions = {
        "linear transition": shipped,
        "linear, 32 wide": make_transition("linear", dc.replace(config, hidden=32)),
        "recurrent transition": load_dynamics_net(SHIPPED_RECURRENT_DYNAMICS_NET).transition,
    }
    for label, transition in transitions.items():
        state = torch.zeros(transition.state_dim)
        cost = pose_space_rollout(transition, torch.zeros(pose_dim))
        commands[f"{label}, 20000 x 8"] = (MPPI(cost, 1, mppi_config), state)
        if transition is shipped:  # the same rollouts through forward (rollout_step's baseline)
            forward = batched_rollout(transition, lambda s, u: (s[:, :pose_dim] ** 2).sum(-1))
            commands["linear, forward, 20000 x 8"] = (MPPI(forward, 1, mppi_config), state)
    default = dc.replace(
        mppi_config,
        samples=MPPI_PRESETS["learned"].samples,
        horizon=MPPI_PRESETS["learned"].horizon,
    )
    counts = f"{default.samples} x {default.horizon}"
    for label in ("linear transition", "recurrent transition"):
        transition = transitions[label]
        cost = pose_space_rollout(transition, torch.zeros(pose_dim))
        state = torch.zeros(transition.state_dim)
        commands[f"{label}, {counts}"] = (MPPI(cost, 1, default), state)
    times = {label: [] for label in commands}
    for round_ in range(repeats + 1):
        for label, (mppi, state) in commands.items():
            start = time.perf_counter()
            mppi.command(state)
            if round_:
                times[label].append(time.perf_counter() - start)
    return {label: 1.0 / float(np.median(t)) for label, t in times.items()}
