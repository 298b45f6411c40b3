"""Dynamics-Nets' transitions: eq. 3.11 by hand, sequence training on a known system."""

import pytest
import torch

from learned_systems.dynamics.mppi import batched_rollout
from learned_systems.dynamics.networks import (
    LinearTransition,
    RecurrentTransition,
    TransitionConfig,
    make_transition,
    multi_step_error,
    open_loop,
    pose_space_rollout,
    random_windows,
    train_sequences,
)


def test_linear_transition_is_eq_3_11():
    config = TransitionConfig(pose_dim=2, control_dim=1, hidden=8, alpha=0.1)
    model = LinearTransition(config)
    with torch.no_grad():  # h_lin outputs the constants w = (1, 3), b = (0.1, 0), o = (0.01, 0.02)
        model.h_lin[-1].bias.copy_(torch.tensor([1.0, 3.0, 0.1, 0.0, 0.01, 0.02]))
    state = torch.tensor([[1.0, 2.0, 0.5, -1.0]])  # p = (1, 2), v = (0.5, -1)
    out = model(state, torch.tensor([[2.0]]))
    # a = w u + b = (2.1, 6); v' = v + 0.1 a = (0.71, -0.4); p' = p + 0.1 v' + o
    assert out[0].tolist() == pytest.approx([1.081, 1.98, 0.71, -0.4])
    model.config.acceleration_scale = 2.0  # a = 2 (w u + b) = (4.2, 12); v' = (0.92, 0.2)
    out = model(state, torch.tensor([[2.0]]))
    assert out[0].tolist() == pytest.approx([1.102, 2.04, 0.92, 0.2])
    stepped = model.rollout_step()(state.clone(), torch.tensor([[2.0]]))
    assert stepped[0].tolist() == pytest.approx([1.102, 2.04, 0.92, 0.2])


@pytest.mark.parametrize("control_dim,dtype", [(1, torch.float32), (2, torch.float64)])
def test_linear_rollout_step_is_forward(control_dim, dtype):
    config = TransitionConfig(pose_dim=4, control_dim=control_dim, hidden=8)
    config.acceleration_scale = 1 / config.alpha
    model = LinearTransition(config).to(dtype)
    torch.manual_seed(0)
    with torch.no_grad():
        for parameter in model.parameters():
            parameter.normal_(0.0, 0.5)
    states, controls = torch.randn(5, 8, dtype=dtype), torch.randn(2, 5, control_dim, dtype=dtype)
    original = states.clone()
    step = model.rollout_step()
    once = step(states, controls[0])
    torch.testing.assert_close(once, model(states, controls[0]), rtol=1e-5, atol=1e-5)
    twice = step(once, controls[1])  # steps on from its own last states
    expected = model(model(states, controls[0]), controls[1])
    torch.testing.assert_close(twice, expected, rtol=1e-5, atol=1e-5)
    assert torch.equal(states, original)  # the caller's states are copied, not stepped
    again = step(states, controls[0])  # a new start of the same size starts over
    torch.testing.assert_close(again, model(states, controls[0]), rtol=1e-5, atol=1e-5)
    shared = states[:1].expand(5, -1)  # one start for every row: h_lin evaluated once
    first = step(shared, controls[0])
    torch.testing.assert_close(first, model(shared, controls[0]), rtol=1e-5, atol=1e-5)
    expected = model(model(shared, controls[0]), controls[1])
    torch.testing.assert_close(step(first, controls[1]), expected, rtol=1e-5, atol=1e-5)
    start, goal = states[0].clone(), torch.randn(4, dtype=dtype)
    plans = torch.randn(6, 3, control_dim, dtype=dtype)
    through_forward = batched_rollout(model, lambda s, u: ((s[:, :4] - goal) ** 2).sum(-1))(
        start, plans
    )
    rollout = pose_space_rollout(model, goal)
    torch.testing.assert_close(rollout(start, plans), through_forward)
    assert torch.equal(start, states[0])
    with torch.no_grad():  # trained in place: the next rollout sees the new weights
        model.h_lin[-1].weight.mul_(-0.5)
    through_forward = batched_rollout(model, lambda s, u: ((s[:, :4] - goal) ** 2).sum(-1))(
        start, plans
    )
    torch.testing.assert_close(rollout(start, plans), through_forward)


def test_untrained_transitions_coast_and_states_start_from_two_poses():
    config = TransitionConfig(pose_dim=3, control_dim=2, alpha=0.02)
    linear = LinearTransition(config)
    p0, p1 = torch.zeros(1, 3), torch.tensor([[0.02, 0.0, -0.04]])
    state = linear.initial_state(p0, p1)
    assert state[0, 3:].tolist() == pytest.approx([1.0, 0.0, -2.0])  # finite-differenced rate
    nxt = linear(state, torch.randn(1, 2))
    assert nxt[0, :3].tolist() == pytest.approx((p1 + 0.02 * state[:, 3:])[0].tolist())
    recurrent = RecurrentTransition(config)
    state = recurrent.initial_state(p0, p1)
    assert state[0, 3:6].tolist() == pytest.approx([1.0, 0.0, -2.0])
    coasted = recurrent(state, torch.randn(1, 2))  # zero head: p' = p + α v, v' = v
    assert coasted[0, :3].tolist() == pytest.approx(nxt[0, :3].tolist())
    assert coasted[0, 3:6].tolist() == pytest.approx([1.0, 0.0, -2.0])
    with pytest.raises(ValueError, match="unknown transition"):
        make_transition("lstm", config)


def oscillator_sequences(n=256, steps=10, dt=0.05, seed=0, gain=(1.0, -2.0)):
    """Two decoupled damped oscillators driven by one control: p'' = -4 p - 0.2 p' + B u,
    B = `gain`."""
    g = torch.Generator().manual_seed(seed)
    p = torch.randn(n, 2, generator=g)
    v = torch.randn(n, 2, generator=g)
    controls = torch.rand(n, steps - 1, 1, generator=g) * 2 - 1
    B = torch.tensor(gain)
    poses = [p]
    for t in range(steps - 1):
        v = v + dt * (-4 * p - 0.2 * v + B * controls[:, t])
        p = p + dt * v
        poses.append(p)
    return torch.stack(poses, 1), controls


@pytest.mark.slow
@pytest.mark.parametrize(
    "kind,factor,window", [("linear", 10.0, None), ("linear", 10.0, 5), ("recurrent", 2.0, None)]
)
def test_sequence_training_reduces_the_multi_step_error(kind, factor, window):
    """Over whole 10-frame sequences (8 predicted steps) or 5-frame windows of them (3),
    the open-loop error at the longest trained horizon falls, on held-out sequences too."""
    torch.manual_seed(0)
    poses, controls = oscillator_sequences()
    model = make_transition(
        kind, TransitionConfig(pose_dim=2, control_dim=1, hidden=32, alpha=0.05)
    )
    horizon = -1 if window is None else window - 3  # multi_step_error's index: step - 1
    before = multi_step_error(model, poses, controls)
    losses = train_sequences(model, poses, controls, iterations=400, lr=3e-3, window=window)
    after = multi_step_error(model, poses, controls)
    assert losses[-1] < losses[0]
    assert after[horizon] * factor < before[horizon]
    held_out = oscillator_sequences(seed=1)
    assert (
        multi_step_error(model, *held_out)[horizon] * factor
        < multi_step_error(make_transition(kind, model.config), *held_out)[horizon]
    )


def test_random_windows_are_consecutive_frames_with_the_controls_between_them():
    sequences, frames = 4, 7
    poses = (100 * torch.arange(sequences)[:, None] + torch.arange(frames)).float()[..., None]
    controls = poses[:, :-1] + 0.5  # control t moves frame t to t + 1
    generator = torch.Generator().manual_seed(0)
    window_poses, window_controls = random_windows(poses, controls, 200, 3, generator)
    assert window_poses.shape == (200, 3, 1) and window_controls.shape == (200, 2, 1)
    first = window_poses[:, 0, 0]
    assert torch.equal(window_poses[..., 0], first[:, None] + torch.arange(3))
    assert torch.equal(window_controls[..., 0], first[:, None] + torch.arange(2) + 0.5)
    assert set((first % 100).int().tolist()) == {0, 1, 2, 3, 4}  # every start is drawn
    assert set((first // 100).int().tolist()) == {0, 1, 2, 3}
    whole, _ = random_windows(poses, controls, 8, None, generator)
    assert torch.equal(whole[:, :, 0] % 100, torch.arange(frames).float().expand(8, -1))
    for window in (2, 8):
        with pytest.raises(ValueError, match="window must be 3 .. 7"):
            random_windows(poses, controls, 8, window)


def test_open_loop_checks_its_inputs_and_the_pose_space_cost_sums_distances():
    model = LinearTransition(TransitionConfig(pose_dim=2, control_dim=1, alpha=0.1))
    with pytest.raises(ValueError, match="T >= 3"):
        open_loop(model, torch.zeros(1, 2, 2), torch.zeros(1, 1, 1))
    state = torch.tensor([1.0, 0.0, 0.0, 0.0])  # at rest at p = (1, 0)
    cost = pose_space_rollout(model, torch.zeros(2), control_cost=0.5)
    controls = torch.ones(4, 3, 1)
    # an untrained model stays at rest: 3 steps of |p|² = 1 plus 0.5 · 1 per step
    assert cost(state, controls).tolist() == pytest.approx([4.5] * 4)
    pushed = LinearTransition(TransitionConfig(pose_dim=1, control_dim=1, alpha=0.1))
    with torch.no_grad():  # w = 1, b = o = 0: a = scale · u
        pushed.h_lin[-1].bias.copy_(torch.tensor([1.0, 0.0, 0.0]))
    start, push = torch.tensor([1.0, 0.0]), torch.ones(1, 1, 1)
    for scale, pose in ((1.0, 1.01), (2.0, 1.02)):  # v' = 0.1 scale, p' = 1 + 0.1 v'
        cost = pose_space_rollout(pushed, torch.zeros(1), control_cost=0.5, control_scale=scale)
        assert cost(start, push).item() == pytest.approx(pose**2 + 0.5)  # ‖u‖² unscaled
    with pytest.raises(ValueError, match="control_scale must be positive"):
        pose_space_rollout(pushed, torch.zeros(1), control_scale=0.0)


@pytest.mark.slow
def test_acceleration_scale_lets_a_small_step_learn_a_strong_control():
    """At α = 0.02 a control's one-step pose change is α² B: with eq. 3.11's c = 1, h_lin
    must grow w to B = (20, -40) from a zero last layer, which 300 Adam steps do not do;
    with c = 1/α it learns B (measured: 1.3, -1.5 against 20.3, -40.2)."""
    dt, gain = 0.02, (20.0, -40.0)
    poses, controls = oscillator_sequences(dt=dt, gain=gain)
    learned = {}
    for scale in (1.0, 1 / dt):
        torch.manual_seed(0)
        model = LinearTransition(
            TransitionConfig(pose_dim=2, control_dim=1, alpha=dt, acceleration_scale=scale)
        )
        train_sequences(model, poses, controls, iterations=300, lr=3e-3)
        state = model.initial_state(poses[:, 0], poses[:, 1])
        with torch.no_grad():
            push, rest = torch.ones(len(state), 1), torch.zeros(len(state), 1)
            pushed = model(state, push) - model(state, rest)
        learned[scale] = pushed[:, :2].mean(0) / dt**2  # = c · w, the learned B
    assert learned[1 / dt].tolist() == pytest.approx(gain, rel=0.1)
    assert (learned[1.0].abs() < 0.25 * torch.tensor(gain).abs()).all()
