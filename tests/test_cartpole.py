"""The cart-pole station and MPPI: physics against hand-derived values, MPPI on a double
integrator, and the ground-truth MPPI balancing the real plant."""

import csv
import dataclasses as dc
import json
from pathlib import Path

import numpy as np
import pytest
import torch
from pydrake.systems.analysis import Simulator

from diagrams.cartpole.scene import (
    DT,
    MAX_FORCE,
    angle_from_upright,
    make_cartpole_station,
    upright_state,
)
from learned_systems.common.presets import preset
from learned_systems.common.run_folder import RunFolderError
from learned_systems.dynamics.cartpole_control import (
    MPPI_PRESETS,
    CartPoleCost,
    CartPoleLoop,
    ExactCartPole,
    exact_controller,
    ground_truth_controller,
)
from learned_systems.dynamics.mppi import (
    MPPI,
    MPPIConfig,
    batched_rollout,
    effective_sample_temperature,
)

CART_MASS, POLE_MASS, POLE_LENGTH, G = 10.0, 1.0, 0.5, 9.81


@pytest.fixture(scope="module")
def station():
    return make_cartpole_station()


def simulate(station, x0, force, seconds):
    simulator = Simulator(station)
    context = simulator.get_mutable_context()
    station.GetInputPort("force").FixValue(context, [force])
    plant = station.GetSubsystemByName("plant")
    plant.SetPositionsAndVelocities(plant.GetMyMutableContextFromRoot(context), x0)
    states = []
    for k in range(int(round(seconds / DT))):
        simulator.AdvanceTo((k + 1) * DT)
        states.append(np.array(station.GetOutputPort("state").Eval(context)))
    return np.array(states)


def test_a_saturated_push_accelerates_the_cart_at_f_over_m(station):
    # pole hanging at rest: the pin force is vertical, so xddot = F / M_cart at t = 0
    states = simulate(station, np.zeros(4), 10 * MAX_FORCE, DT)
    assert states[0, 2] == pytest.approx(MAX_FORCE / CART_MASS * DT, rel=0.02)


def test_free_swing_has_the_period_of_a_pendulum_on_a_free_cart(station):
    # small oscillation of a point mass on a free cart: w^2 = g / l * (M + m) / M
    states = simulate(station, np.array([0.0, 0.05, 0.0, 0.0]), 0.0, 4.0)
    theta = states[:, 1]
    crossings = np.flatnonzero(np.sign(theta[1:]) != np.sign(theta[:-1])) * DT
    period = 2 * np.mean(np.diff(crossings))
    expected = 2 * np.pi / np.sqrt(G / POLE_LENGTH * (CART_MASS + POLE_MASS) / CART_MASS)
    assert period == pytest.approx(expected, rel=0.03)
    # momentum: no external horizontal force, so the centre of mass does not drift
    com = CART_MASS * states[:, 0] + POLE_MASS * (states[:, 0] + POLE_LENGTH * np.sin(states[:, 1]))
    assert np.ptp(com) < 1e-3


def test_the_camera_sees_cart_and_pole_in_their_own_labels_and_colours(station):
    context = station.CreateDefaultContext()
    station.GetInputPort("force").FixValue(context, [0.0])
    labels = station.GetOutputPort("camera0.label_image").Eval(context).data[..., 0]
    rgb = station.GetOutputPort("camera0.rgb_image").Eval(context).data[..., :3].astype(int)
    assert (labels == 1).sum() > 10 and (labels == 2).sum() > 10
    cart, pole = rgb[labels == 1].mean(0), rgb[labels == 2].mean(0)
    assert cart[2] > cart[0] and pole[0] > pole[2]  # blue cart, red pole


def test_cost_is_zero_balanced_at_the_centre_and_highest_hanging():
    cost = CartPoleCost()
    up = cost(torch.from_numpy(upright_state()[None]), torch.zeros(1, 1))
    down = cost(torch.tensor([[0.0, 0.0, 0.0, 0.0]]), torch.zeros(1, 1))
    assert up.item() == pytest.approx(0.0, abs=1e-12)
    assert down.item() == pytest.approx(2 * cost.upright)


def test_angle_from_upright_is_signed_and_wraps_whole_turns():
    theta = np.pi + np.array([0.0, 0.1, -0.1, 2 * np.pi + 0.1, -4 * np.pi - 0.1])
    assert np.allclose(angle_from_upright(theta), [0.0, 0.1, -0.1, 0.1, -0.1])
    assert angle_from_upright(0.0) == pytest.approx(-np.pi)  # hanging


@pytest.mark.parametrize(
    "temperature", [{"temperature": 0.1}, {"effective_fraction": 0.05}], ids=["fixed", "ess"]
)
def test_mppi_drives_a_double_integrator_to_its_goal(temperature):
    dt = 0.1

    def dynamics(x, u):
        v = x[:, 1] + dt * u[:, 0]
        return torch.stack([x[:, 0] + dt * v, v], 1)

    def cost(x, u):
        return (x[:, 0] - 1.0) ** 2 + 0.1 * x[:, 1] ** 2 + 0.01 * u[:, 0] ** 2

    config = MPPIConfig(samples=256, horizon=15, noise_sigma=0.5, **temperature)
    mppi = MPPI(batched_rollout(dynamics, cost), 1, config)
    x = torch.zeros(2)
    for _ in range(60):
        x = dynamics(x[None], mppi.command(x)[None])[0]
    assert x[0].item() == pytest.approx(1.0, abs=0.02) and abs(x[1].item()) < 0.05


def test_effective_sample_temperature_gives_the_asked_effective_sample_size():
    """(sum w)^2 / sum w^2 of w = exp(-excess / T) at the returned T is the target, for
    targets from almost one sample to almost all; equal costs get any T (equal weights);
    and MPPI records the temperature it used."""
    excess = torch.rand(1000, generator=torch.Generator().manual_seed(0)) ** 2 * 50.0
    for target in (1.5, 10.0, 100.0, 900.0):
        weights = torch.softmax(-excess / effective_sample_temperature(excess, target), 0)
        assert (1 / (weights**2).sum()).item() == pytest.approx(target, rel=0.01)
    assert effective_sample_temperature(torch.zeros(5), 2.0) > 0
    config = MPPIConfig(samples=1000, horizon=1, effective_fraction=0.1)
    mppi = MPPI(lambda state, controls: 50.0 * controls[:, 0, 0] ** 2, 1, config)
    mppi.command(torch.zeros(1))
    weights = torch.softmax(-(mppi.last_costs - mppi.last_costs.min()) / mppi.last_temperature, 0)
    assert (1 / (weights**2).sum()).item() == pytest.approx(100.0, rel=0.01)


def test_batched_rollout_in_chunks_equals_all_at_once():
    """Chunking is only a memory layout: a double integrator's summed costs are the same
    to float precision, for a chunk that does not divide the samples, and equal the hand
    rollout of the first sample."""

    def dynamics(x, u):
        return torch.stack([x[:, 0] + 0.1 * x[:, 1], x[:, 1] + 0.1 * u[:, 0]], 1)

    def cost(x, u):
        return x[:, 0] ** 2 + u[:, 0] ** 2

    controls = torch.randn(10, 4, 1, generator=torch.Generator().manual_seed(0))
    state = torch.tensor([1.0, -0.5])
    whole = batched_rollout(dynamics, cost, chunk=100)(state, controls)
    chunked = batched_rollout(dynamics, cost, chunk=3)(state, controls)
    torch.testing.assert_close(chunked, whole)
    x, v, expected = 1.0, -0.5, 0.0
    for u in controls[0, :, 0].tolist():
        x, v = x + 0.1 * v, v + 0.1 * u
        expected += x**2 + u**2
    assert whole[0].item() == pytest.approx(expected, rel=1e-6)


def test_mppi_rejects_bad_settings_and_bad_rollouts():
    with pytest.raises(ValueError, match="positive"):
        MPPIConfig(temperature=0.0)
    with pytest.raises(ValueError, match="below"):
        MPPIConfig(control_min=1.0, control_max=1.0)
    for fraction in (0.0, 1.5):
        with pytest.raises(ValueError, match="effective_fraction"):
            MPPIConfig(effective_fraction=fraction)
    mppi = MPPI(lambda state, controls: torch.zeros(3), 1, MPPIConfig(samples=8, horizon=2))
    with pytest.raises(ValueError, match=r"\(8,\)"):
        mppi.command(torch.zeros(2))
    nan = MPPI(lambda s, c: torch.full((8,), float("nan")), 1, MPPIConfig(samples=8, horizon=2))
    with pytest.raises(FloatingPointError):
        nan.command(torch.zeros(2))


@pytest.mark.slow
def test_ground_truth_mppi_keeps_the_pole_up_from_near_upright():
    loop = CartPoleLoop(ground_truth_controller())
    start = upright_state() + np.array([0.0, 0.15, 0.0, 0.0])  # 8.6 degrees off
    result = loop.run(start, steps=120)
    assert result.balanced
    assert abs(result.states[-1, 0]) < 0.5
    assert result.average_cost < 0.2


def test_exact_cartpole_reads_the_plant_and_steps_as_it_does(station):
    """The batched equations, with the masses, pole length and gravity read from the plant
    (those of the SDF), follow the plant's own discrete steps over 30 random forces from
    random states to float64 rounding, all eight starts in one batch."""
    exact = ExactCartPole()
    assert (exact.cart_mass, exact.pole_mass) == (CART_MASS, POLE_MASS)
    assert (exact.pole_length, exact.gravity) == pytest.approx((POLE_LENGTH, G))
    rng = np.random.default_rng(0)
    starts = np.c_[
        rng.uniform(-0.5, 0.5, 8), rng.uniform(0, 2 * np.pi, 8), rng.uniform(-2, 2, (8, 2))
    ]
    forces = rng.uniform(-MAX_FORCE, MAX_FORCE, (8, 30))
    simulator = Simulator(station)
    context = simulator.get_mutable_context()
    plant = station.GetSubsystemByName("plant")
    plant_context = plant.GetMyMutableContextFromRoot(context)
    states = torch.from_numpy(starts)
    for k in range(30):
        states = exact(states, torch.from_numpy(forces[:, k : k + 1]))
    for start, force, predicted in zip(starts, forces, states.numpy(), strict=True):
        context.SetTime(0.0)
        plant.SetPositionsAndVelocities(plant_context, start)
        simulator.Initialize()
        for k, f in enumerate(force):
            station.GetInputPort("force").FixValue(context, [f])
            simulator.AdvanceTo((k + 1) * DT)
        np.testing.assert_allclose(
            plant.GetPositionsAndVelocities(plant_context), predicted, atol=1e-9
        )


@pytest.mark.slow
def test_exact_mppi_keeps_the_pole_up_from_near_upright():
    """MPPI on the exact model, 2000 x 30 rollouts at an effective sample size of 10%,
    balances the plant from 8.6 degrees off, the cart kept within half a metre."""
    loop = CartPoleLoop(exact_controller(preset(MPPI_PRESETS, "exact", samples=2000)))
    start = upright_state() + np.array([0.0, 0.15, 0.0, 0.0])
    result = loop.run(start, steps=120)
    assert result.balanced
    assert np.abs(result.states[:, 0]).max() < 0.5
    assert result.average_cost < 0.2


@pytest.fixture(scope="module")
def cartpole_data(tmp_path_factory):
    from diagrams.data.common import DatasetConfig
    from diagrams.data.generation import generate_dataset

    out = tmp_path_factory.mktemp("cartpole_data")
    config = DatasetConfig(scenario="cartpole", frames_per_sequence=5, k=1, fps=50.0)
    generate_dataset(config, out, frames=60, progress=False)
    return out


@pytest.mark.slow
def test_near_upright_sequences_are_balanced_or_left_to_fall(tmp_path):
    """The same seeds start from the same near-upright states; an LQR keeps them up, the
    random forces (held 1-5 steps) let them fall (0.4 s at the 4.6 /s instability)."""
    from diagrams.data.common import DatasetConfig
    from diagrams.data.generation import DatasetError, generate_dataset, make_generator

    def run(forces):
        config = DatasetConfig(
            scenario="cartpole", frames_per_sequence=20, upright_fraction=1.0,
            upright_forces=forces,
        )  # fmt: skip
        generator = make_generator(config)
        return [generator.sequence(i) for i in range(3)]

    def lean(sequence):  # |θ − π| per frame, rad
        return np.abs(sequence["joint_positions"][:, 1] - np.pi)

    balanced, falling = run("lqr"), run("random")
    for up, down in zip(balanced, falling, strict=True):
        assert np.array_equal(up["joint_positions"][0], down["joint_positions"][0])
        assert lean(up)[0] < 0.6 and lean(up)[-1] < 0.2
        held = np.diff(np.flatnonzero(np.diff(down["commands"][:, 0])))  # run lengths
        assert np.all((held >= 1) & (held <= 5))
    assert np.mean([lean(s)[-1] for s in falling]) > 2 * np.mean([lean(s)[-1] for s in balanced])
    still = make_generator(
        DatasetConfig(scenario="cartpole", frames_per_sequence=3, upright_fraction=1.0,
                      upright_spread=(0.0, 0.0, 0.0, 0.0))
    ).sequence(0)  # fmt: skip
    assert np.array_equal(still["joint_positions"][0], [0.0, np.pi])
    assert np.array_equal(still["joint_velocities"][0], [0.0, 0.0])
    with pytest.raises(DatasetError, match="upright_forces"):
        DatasetConfig(scenario="cartpole", upright_forces="pid").validate()
    with pytest.raises(DatasetError, match="upright_spread"):
        DatasetConfig(scenario="cartpole", upright_spread=(0.1, -0.1, 0.1, 0.1)).validate()
    # a set written before these settings existed extends with their defaults
    config = DatasetConfig(scenario="cartpole", frames_per_sequence=5, k=1, fps=50.0)
    generate_dataset(config, tmp_path, frames=5, progress=False)
    meta = json.loads((tmp_path / "meta.json").read_text())
    for key in ("upright_fraction", "upright_forces", "upright_spread"):
        del meta["generator"][key]
    (tmp_path / "meta.json").write_text(json.dumps(meta))
    assert generate_dataset(config, tmp_path, frames=10, progress=False).num_frames == 10
    with pytest.raises(DatasetError, match="generator"):
        generate_dataset(dc.replace(config, upright_forces="random"), tmp_path, 15, progress=False)


def test_cartpole_sequences_carry_exact_multi_step_flow(cartpole_data):
    from learned_systems.flow.datasets import Sequences

    data = Sequences(cartpole_data, "all")
    item = data[0]
    assert item["clouds"].shape == (5, 3, 60, 80) and item["controls"].shape == (5, 1)
    assert torch.all(item["flows"][1] == 0)  # the anchor frame does not move from itself
    background = item["labels"] == 0
    assert torch.all(item["flows"][:, :, background] == 0)
    # the cart's points move by the cart's displacement along the rail (world x = camera x)
    cart = item["labels"] == 1
    dx = item["joints"][:, 0] - item["joints"][1, 0]
    assert item["flows"][:, 0][:, cart].mean(-1) == pytest.approx(dx.tolist(), abs=1e-4)
    assert torch.all(item["controls"].abs() <= MAX_FORCE)


def test_sequences_serve_several_data_sets_as_one(cartpole_data, tmp_path):
    """Two data sets of one scene and camera are served one after the other, each sequence
    as its own set serves it; a set whose camera differs is refused, naming the field."""
    import json
    import shutil

    from diagrams.data.format import DatasetError
    from learned_systems.flow.datasets import Sequences

    copy = tmp_path / "copy"
    shutil.copytree(cartpole_data, copy)
    one, two = Sequences(cartpole_data, "all"), Sequences([cartpole_data, copy], "all")
    assert len(two) == 2 * len(one) and two.frames == one.frames
    for i in (0, len(one) - 1):
        for key, value in one[i].items():
            assert torch.equal(two[len(one) + i][key], value), key
    meta = json.loads((copy / "meta.json").read_text())
    meta["intrinsics"]["fx"] *= 2
    (copy / "meta.json").write_text(json.dumps(meta))
    with pytest.raises(DatasetError, match="intrinsics"):
        Sequences([cartpole_data, copy], "all")
    with pytest.raises(DatasetError, match="no data set"):
        Sequences([], "all")


def test_dynamics_net_losses_are_finite_and_train_every_part(cartpole_data):
    from learned_systems.dynamics.networks import DynamicsNet, DynamicsNetConfig
    from learned_systems.flow.datasets import Sequences

    data = Sequences(cartpole_data, "all")
    batch = torch.utils.data.default_collate([data[0], data[1]])
    for kind in ("linear", "recurrent"):
        model = DynamicsNet(DynamicsNetConfig(transition=kind, width=4, fc_width=16, hidden=8))
        losses = model.sequence_losses(batch)
        assert all(torch.isfinite(v) for v in losses.values())
        losses["loss"].backward()
        encoder_grad = next(model.encoder.parameters()).grad
        transition_grad = list(model.transition.parameters())[-1].grad
        assert encoder_grad.abs().sum() > 0 and transition_grad.abs().sum() > 0


def test_encoder_flow_loss_starts_at_no_motion_and_warmup_leaves_the_transition_out(
    cartpole_data,
):
    """An untrained encoder gives every frame the same poses (its last layer is zero), so
    its flow loss is the no-motion loss computed by hand: mean over frames != anchor of
    sum |f|^2 / (0.5 |f| + 1e-3) / (points moving > 1 mm). The warm-up trains the encoder
    alone."""
    from learned_systems.dynamics.networks import DynamicsNet, DynamicsNetConfig
    from learned_systems.flow.datasets import Sequences

    data = Sequences(cartpole_data, "all")
    batch = torch.utils.data.default_collate([data[0], data[1]])
    model = DynamicsNet(DynamicsNetConfig(width=4, fc_width=16, hidden=8))
    losses = model.sequence_losses(batch, warmup=True)
    assert set(losses) == {"encoder_flow_loss", "loss"}
    flows = batch["flows"]
    expected = []
    for frame in (0, *range(2, flows.shape[1])):
        magnitude = flows[:, frame].norm(dim=1)
        moving = (magnitude > 1e-3).sum()
        expected.append((magnitude**2 / (0.5 * magnitude + 1e-3)).sum() / moving)
    assert losses["encoder_flow_loss"].item() == pytest.approx(
        torch.stack(expected).mean().item(), rel=1e-4
    )
    losses["loss"].backward()
    assert model.encoder.poses.out.weight.grad.abs().sum() > 0
    assert all(p.grad is None for p in model.transition.parameters())


def test_the_residual_part_loss_joins_when_asked_and_trains_the_last_pose(cartpole_data):
    import dataclasses as dc

    from learned_systems.dynamics.networks import DynamicsNet, DynamicsNetConfig
    from learned_systems.flow.datasets import Sequences

    data = Sequences(cartpole_data, "all")
    batch = torch.utils.data.default_collate([data[0], data[1]])
    config = DynamicsNetConfig(
        width=4, fc_width=16, hidden=8, static_background=True, residual_part_weight=2.0
    )
    model = DynamicsNet(config)
    assert "residual_part_loss" not in model.sequence_losses(batch, warmup=True)
    losses = model.sequence_losses(batch, warmup=True, residual_part=True)
    encoder_flow, residual = losses["encoder_flow_loss"], losses["residual_part_loss"]
    assert losses["loss"].item() == pytest.approx((encoder_flow + 2.0 * residual).item())
    # The untrained encoder gives every frame the same poses: both parts are at rest, so
    # the weights are the moving points' no-motion errors and the value is their mean
    # square error, weighted by themselves, which exceeds the encoder flow loss (their mean).
    assert residual.item() > encoder_flow.item() > 0
    residual.backward()
    torch.manual_seed(0)
    spread = DynamicsNet(dc.replace(config, pose_init_std=0.01)).encoder.poses.out.weight
    assert model.encoder.poses.out.weight.abs().sum() == 0  # zero by default
    # 192 weights: their sample std is within 30% of 0.01 with overwhelming probability
    assert spread.std().item() == pytest.approx(0.01, rel=0.3)
    head = model.encoder.poses.out.weight.grad.view(
        model.num_poses, -1, *model.encoder.poses.out.weight.shape[1:]
    )
    assert head[-1].abs().sum() > 0 and head[0].abs().sum() == 0  # the last pose only


@pytest.mark.slow
def test_mask_supervision_adds_the_label_loss_and_teaches_each_part_its_mask(cartpole_data):
    """The mask loss is `mask_label_loss` of the anchor frame's masks and joins the total
    with its weight; trained on it, the cart's and the pole's pixels (labels 1, 2) move to
    masks 1 and 2 and the background's stay on mask 0."""
    from learned_systems.dynamics.networks import (
        DynamicsNet,
        DynamicsNetConfig,
        mask_weights_by_label,
    )
    from learned_systems.flow.datasets import Sequences
    from learned_systems.flow.losses import mask_label_loss

    data = Sequences(cartpole_data, "all")
    batch = torch.utils.data.default_collate([data[0], data[1]])
    torch.manual_seed(0)
    config = DynamicsNetConfig(
        width=4, fc_width=16, hidden=8, static_background=True, mask_supervision=3.0
    )
    model = DynamicsNet(config).eval()  # no sharpening noise
    losses = model.sequence_losses(batch, warmup=True)
    masks = model.encode(batch["clouds"][:, 1])[1]
    expected = mask_label_loss(masks, batch["labels"], batch["clouds"][:, 1, 2] > 0)
    assert losses["mask_loss"].item() == pytest.approx(expected.item(), rel=1e-5)
    assert losses["loss"].item() == pytest.approx(
        (losses["encoder_flow_loss"] + 3.0 * expected).item(), rel=1e-5
    )
    assert "mask_loss" not in DynamicsNet(dc.replace(config, mask_supervision=0.0)).sequence_losses(
        batch, warmup=True
    )
    optimizer = torch.optim.Adam(model.encoder.parameters(), lr=1e-2)
    model.train()
    for _ in range(60):
        optimizer.zero_grad()
        model.sequence_losses(batch, warmup=True)["mask_loss"].backward()
        optimizer.step()
    model.eval()
    weights = mask_weights_by_label(model, batch)
    for own, name in enumerate(("background", "cart", "pole")):
        assert int(np.argmax(weights[name])) == own and max(weights[name]) > 0.6, weights


def test_blend_with_labels_moves_the_points_by_the_labels_not_the_masks(cartpole_data):
    """With `blend_with_labels` the encoder flow loss is the normalized 3D loss of the
    anchor's points moved by each label's pose change (one-hot masks), computed here by
    hand; no gradient of it reaches the mask decoder, which it does without the option."""
    from learned_systems.common.se3 import blend_transforms, compose, inverse
    from learned_systems.dynamics.networks import DynamicsNet, DynamicsNetConfig
    from learned_systems.flow.datasets import Sequences
    from learned_systems.flow.losses import normalized_3d_loss, one_hot_masks

    data = Sequences(cartpole_data, "all")
    batch = torch.utils.data.default_collate([data[0], data[1]])
    torch.manual_seed(0)
    config = DynamicsNetConfig(
        width=4, fc_width=16, hidden=8, static_background=True, pose_init_std=0.01
    )
    model = DynamicsNet(dc.replace(config, blend_with_labels=True)).eval()
    loss = model.sequence_losses(batch, warmup=True)["encoder_flow_loss"]
    clouds, flows = batch["clouds"], batch["flows"]
    poses = model.encode(clouds.flatten(0, 1))[0].view(2, clouds.shape[1], -1)
    cloud, labels = clouds[:, 1], one_hot_masks(batch["labels"], 3)
    start = inverse(model.part_transforms(poses[:, 1]))
    by_hand = [
        normalized_3d_loss(
            blend_transforms(cloud, labels, compose(model.part_transforms(poses[:, f]), start))
            - cloud,
            flows[:, f],
            cloud[:, 2] > 0,
        )
        for f in range(clouds.shape[1])
        if f != 1
    ]
    assert loss.item() == pytest.approx(torch.stack(by_hand).mean().item(), rel=1e-5)
    loss.backward()
    decoder = model.encoder.decoder.parameters()
    assert all(p.grad is None or p.grad.abs().sum() == 0 for p in decoder)
    assert model.encoder.poses.out.weight.grad.abs().sum() > 0
    predicted = DynamicsNet(config).eval()
    predicted.load_state_dict(model.state_dict())
    predicted.sequence_losses(batch, warmup=True)["encoder_flow_loss"].backward()
    assert sum(p.grad.abs().sum() for p in predicted.encoder.decoder.parameters()) > 0


def test_static_background_holds_no_pose_and_never_moves():
    """With a static background the pose vector holds K − 1 poses, and mask 0's transform
    is the identity whatever the poses: the two others here are (1, 0, 0) translations and
    a 90° turn about z, which take (1, 0, 0) to (2, 0, 0) and (0, 1, 0)."""
    import numpy as np

    from learned_systems.dynamics.networks import DynamicsNet, DynamicsNetConfig

    small = dict(width=4, fc_width=16, hidden=8, se3_kind="axis_angle")
    model = DynamicsNet(DynamicsNetConfig(static_background=True, **small))
    assert model.num_poses == 2 and model.transition.config.pose_dim == 12
    poses = torch.tensor([[1.0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, np.pi / 2]])
    transforms = model.part_transforms(poses)[0]
    point = torch.tensor([1.0, 0.0, 0.0])
    moved = torch.stack([T[:, :3] @ point + T[:, 3] for T in transforms])
    torch.testing.assert_close(moved, torch.tensor([[1.0, 0, 0], [2.0, 0, 0], [0.0, 1, 0]]))
    assert DynamicsNet(DynamicsNetConfig(**small)).num_poses == 3


def test_encoded_6d_rotations_are_canonical_and_predictions_train_the_transition_alone(
    cartpole_data,
):
    """Encoded 6-D rotations are the orthonormal columns of R less e1, e2 (whatever the
    head's raw output); with the encoder flow and consistency terms at 0 and the anchor
    detached, the open-loop predictions' flow loss reaches the transition and nothing of
    the encoder."""
    from learned_systems.common.se3 import se3_from_params
    from learned_systems.dynamics.networks import DynamicsNet, DynamicsNetConfig
    from learned_systems.flow.datasets import Sequences

    data = Sequences(cartpole_data, "all")
    batch = torch.utils.data.default_collate([data[0], data[1]])
    config = DynamicsNetConfig(
        width=4,
        fc_width=16,
        hidden=8,
        encoder_flow_weight=0.0,
        consistency_weight=0.0,
        se3_kind="rotation_6d",
        detach_anchor=True,
    )
    model = DynamicsNet(config)
    torch.nn.init.normal_(model.encoder.poses.out.weight, std=0.5)
    torch.nn.init.normal_(model.transition.h_lin[-1].weight, std=0.1)
    model.train()
    poses, _ = model.encode(batch["clouds"][:, 0])
    poses = poses.view(2, model.num_poses, 9)
    columns = poses[..., 3:].view(2, model.num_poses, 2, 3) + torch.eye(3)[:2]
    gram = columns @ columns.transpose(-1, -2)
    torch.testing.assert_close(gram, torch.eye(2).expand_as(gram), atol=1e-5, rtol=0)
    raw, _ = model.encoder.pose_parameters(batch["clouds"][:, 0])
    torch.testing.assert_close(
        se3_from_params(poses, "rotation_6d"),
        se3_from_params(raw, "rotation_6d"),
        atol=1e-5,
        rtol=0,
    )
    model.sequence_losses(batch)["loss"].backward()
    assert all(p.grad is None or p.grad.abs().sum() == 0 for p in model.encoder.parameters())
    assert model.transition.h_lin[-1].weight.grad.abs().sum() > 0


def test_transition_pose_loss_is_the_consistency_value_with_the_gradient_reversed(
    cartpole_data,
):
    """The transition's pose loss has the consistency loss's value, ‖prediction −
    encoding‖², but trains the transition and not the encoder."""
    from learned_systems.dynamics.networks import DynamicsNet, DynamicsNetConfig
    from learned_systems.flow.datasets import Sequences

    data = Sequences(cartpole_data, "all")
    batch = torch.utils.data.default_collate([data[0], data[1]])
    model = DynamicsNet(
        DynamicsNetConfig(width=4, fc_width=16, hidden=8, transition_pose_weight=1.0)
    )
    torch.nn.init.normal_(model.encoder.poses.out.weight, std=0.1)
    losses = model.sequence_losses(batch)
    assert losses["transition_pose_loss"].item() == pytest.approx(losses["pose_loss"].item())
    losses["transition_pose_loss"].backward()
    assert all(p.grad is None or p.grad.abs().sum() == 0 for p in model.encoder.parameters())
    assert model.transition.h_lin[-1].weight.grad.abs().sum() > 0


def test_shipped_dynamics_net_pose_space_follows_the_cart_and_the_pole(cartpole_data):
    """The Fig. 3.12 check on the shipped Linear Dynamics-Net, on freshly generated
    sequences: one learned pose dimension alone follows the true cart position (|r| > 0.98;
    0.999-1.000 on data seeds 0-2), another the cosine of the pole angle and another its
    sine (|r| > 0.95; 0.992-0.999 and 0.996-0.998; an earlier model whose pole had no mask
    of its own: 0.3-0.6)."""
    from learned_systems.common.checkpoints import load_dynamics_net
    from learned_systems.dynamics.networks import SHIPPED_DYNAMICS_NET, pose_space_fit
    from learned_systems.flow.datasets import Sequences

    model = load_dynamics_net(SHIPPED_DYNAMICS_NET)
    fit = pose_space_fit(model, Sequences(cartpole_data, "all"))
    assert fit["cart_x"]["best_corr"] > 0.98
    assert fit["pole_cos"]["best_corr"] > 0.95
    assert fit["pole_sin"]["best_corr"] > 0.95


def test_shipped_recurrent_dynamics_net_is_the_linear_ones_encoder_with_a_gru():
    """The shipped Recurrent Dynamics-Net was trained on the Linear one's encoder held
    fixed (models/checkpoints/README.md), so it shares its pose space (Fig. 3.12 above)."""
    from learned_systems.common.checkpoints import load_dynamics_net
    from learned_systems.dynamics.networks import (
        SHIPPED_DYNAMICS_NET,
        SHIPPED_RECURRENT_DYNAMICS_NET,
        RecurrentTransition,
    )

    linear = load_dynamics_net(SHIPPED_DYNAMICS_NET)
    recurrent = load_dynamics_net(SHIPPED_RECURRENT_DYNAMICS_NET)
    assert isinstance(recurrent.transition, RecurrentTransition)
    assert recurrent.transition.config.pose_dim == linear.transition.config.pose_dim
    shared = linear.encoder.state_dict()
    for name, value in recurrent.encoder.state_dict().items():
        assert torch.equal(value, shared[name]), name


@pytest.mark.parametrize(
    "transition, memory, rate_gain",
    [("linear", True, 1.0), ("linear", True, 0.5), ("recurrent", True, 1.0)]
    + [("recurrent", False, 0.5)],
)
def test_pose_state_estimator_gives_a_controller_the_frame_it_acts_on(
    transition, memory, rate_gain
):
    """At each control update a controller reads the encoding of the frame of the true
    state that the ground-truth controller reads, and the rate from the frame before
    (at rest on the first): no frame of lag; with rate_gain g the rate is the low-passed
    difference v_k = (1 - g) v_{k-1} + g (p_k - p_{k-1}) / alpha. The Recurrent model's
    GRU memory follows the frames, or stays zero without `memory`."""
    from pydrake.systems.framework import DiagramBuilder, LeafSystem

    from learned_systems.common.checkpoints import load_dynamics_net
    from learned_systems.dynamics.cartpole_control import CameraPoses, PoseStateEstimator
    from learned_systems.dynamics.networks import (
        SHIPPED_DYNAMICS_NET,
        SHIPPED_RECURRENT_DYNAMICS_NET,
    )

    class Recorder(LeafSystem):
        """What a controller updating every DT sees: the estimate and the true state."""

        def __init__(self, size):
            super().__init__()
            self.seen = []
            self.DeclareVectorInputPort("estimate", size)
            self.DeclareVectorInputPort("true_state", 4)
            self.DeclarePeriodicDiscreteUpdateEvent(DT, 0.0, self._record)

        def _record(self, context, discrete_state):
            inputs = [np.array(self.get_input_port(i).Eval(context)) for i in (0, 1)]
            self.seen.append(inputs)

    shipped = {"linear": SHIPPED_DYNAMICS_NET, "recurrent": SHIPPED_RECURRENT_DYNAMICS_NET}
    model = load_dynamics_net(shipped[transition])
    builder = DiagramBuilder()
    station = builder.AddSystem(make_cartpole_station())
    cloud = station.GetOutputPort("camera0.point_cloud")
    estimator = builder.AddSystem(
        PoseStateEstimator(model, tuple(cloud.Allocate().get_value().shape[1:]), rate_gain, memory)
    )
    recorder = builder.AddSystem(Recorder(model.transition.state_dim))
    builder.Connect(cloud, estimator.GetInputPort("point_cloud"))
    builder.Connect(estimator.get_output_port(), recorder.get_input_port(0))
    builder.Connect(station.GetOutputPort("state"), recorder.get_input_port(1))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    for system in (station, estimator):  # the cart pushed: every frame differs
        system.GetInputPort("force").FixValue(system.GetMyMutableContextFromRoot(context), [50.0])
    simulator.AdvanceTo(3.5 * DT)
    p_dim, alpha = model.transition.config.pose_dim, model.config.alpha
    assert len(recorder.seen) == 4
    poses, rate, camera_poses = [], np.zeros(p_dim), CameraPoses(model)
    for k, (estimate, true_state) in enumerate(recorder.seen):
        poses.append(camera_poses(true_state).numpy())
        np.testing.assert_allclose(estimate[:p_dim], poses[-1], atol=1e-5)
        if k > 0:
            rate = (1 - rate_gain) * rate + rate_gain * (poses[-1] - poses[-2]) / alpha
        np.testing.assert_allclose(estimate[p_dim : 2 * p_dim], rate, atol=1e-3)
        hidden = estimate[2 * p_dim :]
        assert len(hidden) == (0 if transition == "linear" else model.transition.config.hidden)
        if transition == "recurrent":  # zero until a second frame; then as `memory` says
            assert (np.abs(hidden).max() > 0) == (memory and k > 0)
    assert np.abs(poses[-1] - poses[0]).max() > 1e-3
    with pytest.raises(ValueError, match="rate_gain"):
        PoseStateEstimator(model, (4, 4), rate_gain=0.0)


def test_learned_mppi_loop_runs_from_the_camera_with_an_untrained_model():
    from learned_systems.dynamics.cartpole_control import learned_controller
    from learned_systems.dynamics.networks import DynamicsNet, DynamicsNetConfig

    model = DynamicsNet(DynamicsNetConfig(width=4, fc_width=16, hidden=8)).eval()
    config = MPPIConfig(
        samples=64, horizon=4, temperature=0.1, noise_sigma=30.0,
        control_min=-MAX_FORCE, control_max=MAX_FORCE, normalize_costs=True,
    )  # fmt: skip
    controller, observer = learned_controller(model, config)
    loop = CartPoleLoop(controller, observer=observer, cameras=True)
    result = loop.run(np.zeros(4), steps=5)
    assert result.states.shape == (5, 4) and np.all(np.abs(result.forces) <= MAX_FORCE)
    assert len(result.compute_s) >= 5


@pytest.mark.slow
def test_cartpole_script_runs_ground_truth_and_exact_and_refuses_bad_input(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    from diagrams.logs.mcap_reader import LogReader
    from learned_systems.dynamics.networks import SHIPPED_DYNAMICS_NET

    script = Path(__file__).resolve().parent.parent / "scripts" / "cartpole_mppi.py"
    (tmp_path / "junk.pt").write_text("not a checkpoint")
    for flags, message in [
        (["--linear-checkpoint", str(tmp_path / "none.pt")], "--linear-checkpoint: no such file"),
        (["--linear-checkpoint", str(tmp_path / "junk.pt")], "cannot read checkpoint"),
    ]:
        bad = subprocess.run(
            [sys.executable, str(script), "--model", "linear", *flags],
            capture_output=True,
            text=True,
        )
        assert bad.returncode == 2 and message in bad.stderr, bad.stderr
    wrong_kind = ["--model", "recurrent", "--recurrent-checkpoint", str(SHIPPED_DYNAMICS_NET)]
    bad = subprocess.run([sys.executable, str(script), *wrong_kind], capture_output=True, text=True)
    assert bad.returncode == 2 and "holds a linear transition" in bad.stderr, bad.stderr
    bad = [sys.executable, str(script), "--model", "exact", "--exact-effective-fraction", "0"]
    bad = subprocess.run(bad, capture_output=True, text=True)
    assert bad.returncode == 2 and "--exact-effective-fraction: must be in (0, 1]" in bad.stderr, (
        bad.stderr
    )
    args = ["--steps", "10", "--samples", "8", "--horizon", "5", "--out", str(tmp_path)]
    exact = ["--exact-samples", "64", "--exact-horizon", "6"]
    result = subprocess.run(
        [sys.executable, str(script), "--model", "ground_truth", "exact", *args, *exact],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stderr
    assert "| ground_truth | 8 | 5 |" in result.stdout and "| exact | 64 | 6 |" in result.stdout
    assert (tmp_path / "exact_0.mcap").exists()
    for name in ("config.json", "results.json", "table.md", "metrics.csv", "trajectories.png"):
        assert (tmp_path / name).exists(), name
    # the initial state and one message per control step
    assert LogReader(tmp_path / "ground_truth_0.mcap").topics()["/cartpole/state"][1] == 11


def test_a_stopped_dynamics_run_resumes_exactly(cartpole_data, tmp_path):
    """Stopped after 3 iterations (mid-epoch: 2 sequences a batch) and resumed to 7, a run
    ends with the weights and losses of one that ran 7 straight: the sampler, the
    optimizer and the RNG continue where they were."""
    from learned_systems.common.checkpoints import load_dynamics_net
    from learned_systems.dynamics.networks import DynamicsNet, DynamicsNetConfig
    from learned_systems.dynamics.training import DynamicsTrainConfig, train_dynamics

    def run(out, iterations, resume=False):
        torch.manual_seed(0)  # as the script does before it builds the model
        model = DynamicsNet(DynamicsNetConfig(width=4, fc_width=16, hidden=8, warmup_iterations=2))
        config = DynamicsTrainConfig(iterations=iterations, batch_size=2, val_every=3)
        return train_dynamics(model, cartpole_data, out, config, resume=resume)

    run(tmp_path / "straight", 7)
    run(tmp_path / "stopped", 3)
    with pytest.raises(RunFolderError, match="already holds a run"):
        run(tmp_path / "stopped", 7)
    run(tmp_path / "stopped", 7, resume=True)
    straight, stopped = (load_dynamics_net(tmp_path / r / "checkpoints" / "last.pt") for r in
                         ("straight", "stopped"))  # fmt: skip
    for name, value in straight.state_dict().items():
        assert torch.equal(value, stopped.state_dict()[name]), name
    rows = [
        list(csv.DictReader(open(tmp_path / r / "metrics.csv"))) for r in ("straight", "stopped")
    ]
    assert [r["iteration"] for r in rows[1]] == [str(i) for i in range(1, 8)]
    assert [r["loss"] for r in rows[0]] == [r["loss"] for r in rows[1]]


@pytest.mark.slow
def test_train_dynamics_script_writes_its_run_folder(cartpole_data, tmp_path):
    """scripts/train_dynamics.py end to end on the tiny data set: a warm-up iteration, two
    joint ones, validation, the run folder's files; a missing data set exits 2."""
    import csv
    import json
    import subprocess
    import sys

    from learned_systems.common.checkpoints import load_dynamics_net

    script = [sys.executable, str(Path(__file__).parents[1] / "scripts" / "train_dynamics.py")]
    out = tmp_path / "run"
    args = ["--data", str(cartpole_data), "--iterations", "3", "--warmup-iterations", "1"]
    args += ["--val-every", "2", "--batch-size", "2", "--width", "4", "--out", str(out)]
    args += ["--static-background", "--mask-supervision", "0.5", "--blend-with-labels"]
    result = subprocess.run(script + args, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-2000:]
    for name in ("config.json", "metrics.csv", "loss.png", "pose_space.png", "results.json"):
        assert (out / name).is_file(), name
    results = json.loads((out / "results.json").read_text())
    assert results["iterations"] == 3 and results["val_no_motion_flow_loss"] > 0
    assert np.isfinite(results["final_val_flow_loss"])
    # a row per iteration: the warm-up's without the transition's losses, validation at 2, 3
    with open(out / "metrics.csv") as f:
        rows = list(csv.DictReader(f))
    assert [r["iteration"] for r in rows] == ["1", "2", "3"]
    assert rows[0]["flow_loss"] == "" and rows[1]["flow_loss"] != ""
    assert [r["val_flow_loss"] != "" for r in rows] == [False, True, True]
    assert rows[1]["val_masks"].startswith("background ")
    assert all(float(r["mask_loss"]) > 0 for r in rows)
    first = load_dynamics_net(out / "checkpoints" / "last.pt")
    assert first.config.warmup_iterations == 1 and first.config.mask_supervision == 0.5
    assert first.config.blend_with_labels
    assert (out / "checkpoints" / "iteration_000002.pt").is_file()
    missing = ["--data", str(tmp_path / "none"), "--out", str(out)]
    bad = subprocess.run(script + missing, capture_output=True, text=True, timeout=600)
    assert bad.returncode == 2 and "error:" in bad.stderr
    # a second stage: a Recurrent transition on the first run's encoder, held fixed
    stage = ["--data", str(cartpole_data), "--iterations", "2", "--batch-size", "2"]
    stage += ["--encoder-from", str(out / "checkpoints" / "last.pt"), "--freeze-encoder"]
    stage += ["--warmup-iterations", "0", "--transition", "recurrent", "--hidden", "8"]
    stage += ["--out", str(tmp_path / "stage")]
    result = subprocess.run(script + stage, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-2000:]
    second = load_dynamics_net(tmp_path / "stage" / "checkpoints" / "last.pt")
    assert second.config.transition == "recurrent" and second.config.width == 4
    assert second.config.hidden == 8 and second.transition.gru.hidden_size == 8
    for name, value in first.encoder.state_dict().items():
        assert torch.equal(value, second.encoder.state_dict()[name]), name
    alone = [
        "--data",
        str(cartpole_data),
        "--freeze-encoder",
        "--warmup-iterations",
        "0",
        "--out",
        str(out),
    ]
    unfrozen = subprocess.run(script + alone, capture_output=True, text=True, timeout=600)
    assert unfrozen.returncode == 2 and "--freeze-encoder needs" in unfrozen.stderr
    # --pose-only: the transition alone on the encoded training split, on 3-frame windows,
    # of two data sets as one (here the same set twice)
    pose_only = stage[:-1] + [str(tmp_path / "pose_only"), "--pose-only", "--window", "3"]
    pose_only[pose_only.index("--data") + 1 : pose_only.index("--data") + 2] = [
        str(cartpole_data),
        str(cartpole_data),
    ]
    result = subprocess.run(script + pose_only, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr[-2000:]
    errors = json.loads((tmp_path / "pose_only" / "results.json").read_text())
    assert len(errors["val_pose_error_by_step"]) == 3  # 5-frame sequences: 3 predicted steps
    recorded = json.loads((tmp_path / "pose_only" / "config.json").read_text())["data"]
    assert recorded == [str(cartpole_data)] * 2
    too_long = stage[:-1] + [str(tmp_path / "too_long"), "--pose-only", "--window", "6"]
    too_long = subprocess.run(script + too_long, capture_output=True, text=True, timeout=600)
    assert too_long.returncode == 2 and "--window must be 3 .. 5" in too_long.stderr
    with open(tmp_path / "pose_only" / "metrics.csv") as f:
        rows = list(csv.DictReader(f))
    assert np.isfinite(float(rows[0]["transition_pose_loss"])) and rows[0]["flow_loss"] == ""
    third = load_dynamics_net(tmp_path / "pose_only" / "checkpoints" / "last.pt")
    for trained in (second, third):  # the zero-initialised head moved: the transition trained
        assert trained.transition.head.weight.abs().sum() > 0
    for name, value in first.encoder.state_dict().items():
        assert torch.equal(value, third.encoder.state_dict()[name]), name
    loose = [a for a in pose_only if a != "--freeze-encoder"]
    refused = subprocess.run(script + loose, capture_output=True, text=True, timeout=600)
    assert refused.returncode == 2 and "--pose-only needs" in refused.stderr
    stage[stage.index("--encoder-from") + 1] = str(tmp_path / "none.pt")
    absent = subprocess.run(script + stage, capture_output=True, text=True, timeout=600)
    assert absent.returncode == 2 and "--encoder-from: no such file" in absent.stderr


def test_dynamics_net_checkpoints_refuse_other_formats(tmp_path):
    """A format-2 Linear checkpoint loads; a format-2 Recurrent one (its GRU did not read
    the pose rate) and an unknown format are refused with the version named. A checkpoint
    from before `acceleration_scale` loads with eq. 3.11's c = 1, which it was trained
    with."""
    from learned_systems.common.checkpoints import load_dynamics_net, save_dynamics_net
    from learned_systems.dynamics.networks import DynamicsNet, DynamicsNetConfig

    for kind, version, loads in (
        ("linear", 2, True),
        ("recurrent", 2, False),
        ("linear", 1, False),
    ):
        path = tmp_path / f"{kind}_{version}.pt"
        model = DynamicsNet(DynamicsNetConfig(transition=kind, width=4, fc_width=16, hidden=8))
        save_dynamics_net(path, model, iteration=0)
        payload = torch.load(path, weights_only=False)
        payload["format_version"] = version
        del payload["config"]["acceleration_scale"]
        torch.save(payload, path)
        if loads:
            loaded = load_dynamics_net(path)
            assert loaded.config.transition == kind
            assert (
                loaded.transition.config.acceleration_scale
                == 1.0
                != model.config.acceleration_scale
            )
        else:
            with pytest.raises(ValueError, match=f"format version {version}"):
                load_dynamics_net(path)


@pytest.mark.slow
def test_the_shipped_linear_model_answers_the_force_as_the_plant_does():
    """From 8° at rest, ±50 N for 15 steps move the shipped Linear model's predicted poses
    apart about as far as they move the encodings of the plant's states, and the same way
    (its gain measured 0.94, cosine 0.998); along a plant trajectory its open-loop errors
    are finite, and a window past the end of the trajectory is refused; the force that
    holds the pole still pushes under the tilt, for the model as for the plant."""
    from learned_systems.common.checkpoints import load_dynamics_net
    from learned_systems.dynamics.cartpole_control import CameraPoses
    from learned_systems.dynamics.diagnostics import (
        errors_along,
        force_response,
        holding_forces,
        plant_states,
    )
    from learned_systems.dynamics.networks import SHIPPED_DYNAMICS_NET

    model = load_dynamics_net(SHIPPED_DYNAMICS_NET).eval()
    camera = CameraPoses(model)
    start = upright_state() + np.array([0.0, np.deg2rad(8.0), 0.0, 0.0])
    (response,) = force_response(model, [start], 50.0, 15, camera)
    assert len(response["ratio"]) == len(response["cosine"]) == 15
    assert 0.5 < response["ratio"][-1] < 2.0 and response["cosine"][-1] > 0.95
    forces = np.zeros(31)
    states = np.vstack([start, plant_states(start, forces[:-1])])  # state k + 1 after force k
    (along,) = errors_along(model, states, forces, [0.2], 10, camera)
    assert len(along["relative_error"]) == 10 and np.isfinite(along["relative_error"]).all()
    with pytest.raises(ValueError, match="too few"):
        errors_along(model, states, forces, [0.5], 10, camera)
    # at rest upright the plant needs no force; tilted, a push under the pole (measured:
    # the plant's -10/0/+10 N at +5/0/-5 degrees, the model's -5/+10/+25 N)
    held = holding_forces(model, [-5.0, 0.0, 5.0], np.arange(-50.0, 51.0, 5.0), 5, camera)
    assert held[1]["plant_force"] == 0.0
    for key in ("model_force", "plant_force"):
        assert held[0][key] > held[2][key]
