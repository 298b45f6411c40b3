"""Visuomotor servoing (thesis 3.4): the control law on problems with known answers, the
systems' safety behaviour, and closed loops in the Baxter station."""

import importlib.util
import json
import logging
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from torch import nn

from diagrams.logs.mcap_reader import LogReader
from diagrams.sim.station import moved_camera_pose
from learned_systems.common.checkpoints import load_flow_model, save_flow_model
from learned_systems.common.se3 import blend_transforms, compose, se3_from_params
from learned_systems.flow.networks import ModelConfig, PoseTransition, make_model
from learned_systems.flow.training import TrainConfig
from learned_systems.visuomotor.diagnostics import encoder_bound, pose_sensitivity
from learned_systems.visuomotor.loop import (
    CAMERA,
    SHIPPED_CHECKPOINT,
    SHIPPED_POSE_SPACE_CHECKPOINT,
    ServoLoop,
)
from learned_systems.visuomotor.servo import (
    ServoConfig,
    at_masks,
    backprop_direction,
    centroid_features,
    centroid_predictor,
    cloud_predictor,
    finite_difference_jacobian,
    gauss_newton_direction,
    linear_predictor,
    mask_centroids,
    pose_predictor,
    servo_command,
    shifted,
    visibility_weighted,
)
from learned_systems.visuomotor.systems import (
    FlowPredictorSystem,
    LearnedPoseModel,
    ObservationSpaceServo,
    OnePeriodLate,
    PoseEncoderSystem,
    PoseEstimate,
    PoseSpaceServo,
    PoseTransitionSystem,
)
from learned_systems.visuomotor.tasks import (
    PERTURBATIONS,
    SUCCESS_DEG,
    ServoTask,
    baxter_arm_limits,
    benchmark_tasks,
    data_joint_box,
    prediction_horizon,
)


def test_gauss_newton_step_is_the_damped_least_squares_solution():
    g = torch.Generator().manual_seed(0)
    A = torch.randn(12, 7, generator=g, dtype=torch.float64)
    b = torch.randn(12, generator=g, dtype=torch.float64)
    y = torch.randn(12, generator=g, dtype=torch.float64)
    config = ServoConfig(damping=1e-4)
    direction, residual = gauss_newton_direction(linear_predictor(A, b), y, 7, config)
    expected = torch.linalg.solve(A.T @ A + 1e-4 * torch.eye(7, dtype=A.dtype), A.T @ (b - y))
    torch.testing.assert_close(residual, b - y)
    torch.testing.assert_close(direction, expected, rtol=1e-6, atol=1e-8)


def random_transition(seed: int = 0) -> tuple[PoseTransition, torch.Tensor]:
    torch.manual_seed(seed)
    transition = PoseTransition(ModelConfig(num_masks=3, fc_width=16, control_dim=7)).double()
    for parameter in transition.parameters():  # the delta head starts at zero: randomise
        parameter.data.normal_(0.0, 0.3)
    poses = se3_from_params(0.5 * torch.randn(3, 6, dtype=torch.float64))
    return transition.eval(), poses


def test_finite_difference_jacobian_matches_autograd():
    transition, poses = random_transition()
    predict = pose_predictor(transition, poses)
    _, jacobian = finite_difference_jacobian(predict, 7, 1e-6, poses)
    exact = torch.autograd.functional.jacobian(
        lambda u: predict(u[None])[0], torch.zeros(7, dtype=torch.float64)
    )
    assert jacobian.shape == (36, 7)
    torch.testing.assert_close(jacobian, exact, rtol=1e-4, atol=1e-5)


@pytest.mark.parametrize("method", ["gn", "bp"])
def test_zero_error_gives_zero_command(method):
    A = torch.randn(12, 7, dtype=torch.float64)
    predict = linear_predictor(A, torch.ones(12, dtype=torch.float64))
    u, error = servo_command(
        predict, predict(torch.zeros(1, 7, dtype=torch.float64))[0], 7, ServoConfig(method=method)
    )
    assert error == 0.0
    np.testing.assert_array_equal(u, np.zeros(7))


@pytest.mark.parametrize("method", ["gn", "bp"])
def test_speed_is_u_max_far_from_the_goal_and_decays_near_it(method):
    A = torch.eye(7, dtype=torch.float64)
    config = ServoConfig(method=method, max_speed=1.0, decay_fraction=0.25)
    predict = linear_predictor(A, torch.zeros(7, dtype=torch.float64))
    far = torch.full((7,), 1.0, dtype=torch.float64)
    u, error = servo_command(predict, far, 7, config)
    assert np.linalg.norm(u) == pytest.approx(1.0)
    assert u == pytest.approx(np.full(7, 1 / np.sqrt(7)), rel=1e-3)  # towards the target
    u, _ = servo_command(predict, 0.1 * far, 7, config, initial_residual_norm=error)
    assert np.linalg.norm(u) == pytest.approx(0.1 / 0.25, rel=1e-6)  # ‖r‖ = 0.1 ‖r0‖


def test_step_speed_commands_the_gauss_newton_step_capped_at_u_max():
    # f(u) = 2u, target 0.2·(1, -2, 0, ...): the step that reaches it is u = (0.1, -0.2, 0,
    # ...), shorter than u_max = 1, so it is commanded as it is (up to the damping λ/4);
    # ten times as far, the same direction at u_max
    A = 2.0 * torch.eye(7, dtype=torch.float64)
    config = ServoConfig(speed="step", damping=1e-4)
    predict = linear_predictor(A, torch.zeros(7, dtype=torch.float64))
    near = torch.tensor([0.2, -0.4, 0, 0, 0, 0, 0], dtype=torch.float64)
    u, _ = servo_command(predict, near, 7, config)
    assert u == pytest.approx([0.1, -0.2, 0, 0, 0, 0, 0], rel=1e-4, abs=1e-12)
    u, _ = servo_command(predict, 10 * near, 7, config)
    assert np.linalg.norm(u) == pytest.approx(1.0)
    assert u[:2] == pytest.approx(np.array([1.0, -2.0]) / np.sqrt(5), rel=1e-6)
    with pytest.raises(ValueError, match="speed 'step' needs method 'gn'"):
        ServoConfig(method="bp", speed="step").validate()
    with pytest.raises(ValueError, match="speed must be one of"):
        ServoConfig(speed="fast").validate()


@pytest.mark.parametrize("method", ["gn", "bp"])
def test_controlling_the_first_joints_holds_the_others_and_solves_for_those(method):
    # f(u) = u: the target asks for +1 on every control; with 6 controlled, the step is
    # the unit vector over those six and the seventh stays 0
    predict = linear_predictor(
        torch.eye(7, dtype=torch.float64), torch.zeros(7, dtype=torch.float64)
    )
    target = torch.ones(7, dtype=torch.float64)
    u, error = servo_command(predict, target, 7, ServoConfig(method=method, controlled_joints=6))
    assert u[6] == 0.0 and error == pytest.approx(np.sqrt(7))
    assert u[:6] == pytest.approx(np.full(6, 1 / np.sqrt(6)), rel=1e-3)
    with pytest.raises(ValueError, match="controlled_joints"):
        ServoConfig(controlled_joints=-1).validate()


def test_mask_centroids_are_the_mask_weighted_means_of_the_valid_points():
    # a 1x4 cloud: points at x = 0, 1, 2, 3 m (z = 1), the last without depth (z = 0)
    cloud = torch.tensor([[[[0.0, 1, 2, 3]], [[0.0, 0, 0, 0]], [[1.0, 1, 1, 0]]]])
    masks = torch.tensor([[[[1.0, 1, 0, 0]], [[0.0, 0, 1, 1]], [[0.5, 0, 0.5, 0]]]])
    centroids = mask_centroids(cloud, masks)
    expected = torch.tensor([[[0.5, 0, 1], [2.0, 0, 1], [1.0, 0, 1]]])  # the 4th point left out
    torch.testing.assert_close(centroids, expected)


class FixedDeltas(nn.Module):
    """A transition whose deltas turn part 1 about z by u0·0.1 rad and shift it by
    (u1, u2, 0)·0.1 m; part 0 stays."""

    def forward(self, poses, controls):
        params = torch.zeros(len(controls), 2, 6, dtype=controls.dtype)
        params[:, 1, 0:2] = 0.1 * controls[:, 1:3]
        params[:, 1, 5] = 0.1 * controls[:, 0]
        return se3_from_params(params)


def test_centroid_predictor_moves_each_parts_centroid_by_its_delta():
    # one-hot masks: part 1's centroid c goes to R c + t, part 0's stays
    g = torch.Generator().manual_seed(0)
    cloud = torch.randn(3, 4, 5, generator=g, dtype=torch.float64) + torch.tensor(
        [0.0, 0.0, 2.0], dtype=torch.float64
    ).view(3, 1, 1)
    masks = torch.zeros(2, 4, 5, dtype=torch.float64)
    masks[1, :, :2] = 1.0
    masks[0] = 1 - masks[1]
    poses = torch.eye(3, 4, dtype=torch.float64).expand(2, 3, 4)
    predict = centroid_predictor(FixedDeltas(), poses, cloud, masks)
    u = torch.tensor([[0.0, 0, 0], [2.0, 0.5, -1.0]], dtype=torch.float64)
    predicted = predict(u).view(2, 2, 3)
    c = mask_centroids(cloud[None], masks[None])[0]
    torch.testing.assert_close(predicted[0], c)  # zero control: the identity deltas
    angle = torch.tensor(0.2, dtype=torch.float64)
    R = torch.tensor(
        [[angle.cos(), -angle.sin(), 0], [angle.sin(), angle.cos(), 0], [0, 0, 1]],
        dtype=torch.float64,
    )
    torch.testing.assert_close(predicted[1, 1], R @ c[1] + torch.tensor([0.05, -0.1, 0.0]).double())
    torch.testing.assert_close(predicted[1, 0], c[0])
    # differentiable in the control, so backprop can servo in this space too
    controls = torch.zeros(1, 3, dtype=torch.float64, requires_grad=True)
    (grad,) = torch.autograd.grad(predict(controls)[0, 3], controls)  # part 1's x
    assert grad[0, 1] == pytest.approx(0.1)  # ∂x/∂u1 = 0.1 m per unit


def test_centroid_predictor_equals_the_centroids_of_the_blended_cloud():
    # soft masks and some points without depth: the predictor's closed form against moving
    # every point with the transform layer and taking the masks' centroids of the result
    transition, poses = random_transition()
    g = torch.Generator().manual_seed(1)
    cloud = torch.randn(3, 6, 8, generator=g, dtype=torch.float64)
    cloud[2] = cloud[2].abs() + 0.5
    cloud[:, 0, :3] = 0.0  # no return
    masks = torch.softmax(2 * torch.randn(3, 6, 8, generator=g, dtype=torch.float64), dim=0)
    controls = torch.randn(4, 7, generator=g, dtype=torch.float64)
    n = len(controls)
    moved = blend_transforms(
        cloud.expand(n, -1, -1, -1),
        masks.expand(n, -1, -1, -1),
        transition(poses.expand(n, -1, -1, -1), controls),
    )
    expected = mask_centroids(moved, masks.expand(n, -1, -1, -1), (cloud[2] > 0)[None, None])
    predicted = centroid_predictor(transition, poses, cloud, masks)(controls)
    torch.testing.assert_close(predicted, expected.flatten(1), rtol=1e-10, atol=1e-12)


def test_centroid_features_are_the_centroids_then_the_masks_weights_over_valid_points():
    cloud = torch.zeros(3, 2, 2)
    cloud[:, 0, 0] = torch.tensor([1.0, 0.0, 2.0])
    cloud[:, 0, 1] = torch.tensor([3.0, 0.0, 2.0])
    cloud[:, 1, 0] = torch.tensor([0.0, 1.0, 4.0])  # (1, 1) has no depth
    masks = torch.zeros(2, 2, 2)
    masks[0, 0] = 1.0  # the top row
    masks[1, 1] = 1.0  # the bottom row: one valid point
    features = centroid_features(cloud, masks)
    torch.testing.assert_close(features, torch.tensor([2.0, 0, 2, 0, 1, 4, 2, 1]))


def test_coarse_masks_see_every_other_point_of_the_cloud():
    # masks of a decoder at stride 2 on a 5x6 cloud (3x3 of them): the centroid space
    # takes the points (2i, 2j), one real point per block, as the network's own input is
    # subsampled, not the block's points, which at an edge of the arm lie behind it
    g = torch.Generator().manual_seed(2)
    cloud = torch.randn(3, 5, 6, generator=g, dtype=torch.float64)
    cloud[2] = cloud[2].abs() + 0.5
    cloud[:, 2, 2] = 0.0  # no return at a kept point
    masks = torch.softmax(torch.randn(3, 3, 3, generator=g, dtype=torch.float64), dim=0)
    kept = cloud[:, ::2, ::2]
    torch.testing.assert_close(at_masks(cloud, masks), kept)
    assert at_masks(cloud, torch.ones(3, 5, 6)) is cloud
    torch.testing.assert_close(centroid_features(cloud, masks), centroid_features(kept, masks))
    transition, poses = random_transition()
    controls = torch.randn(4, 7, generator=g, dtype=torch.float64)
    torch.testing.assert_close(
        centroid_predictor(transition, poses, cloud, masks)(controls),
        centroid_predictor(transition, poses, kept, masks)(controls),
    )
    with pytest.raises(ValueError, match=r"masks \(2, 3\) are not the cloud \(5, 6\)"):
        at_masks(cloud, torch.ones(3, 2, 3))


def test_visibility_weighted_shrinks_the_error_of_a_part_seen_less_than_at_the_target():
    # part 0 in view as much as at the target keeps its residual; part 1, half as much in
    # view, halves it; both keep their Jacobians' directions, scaled alike
    goal = torch.tensor([0.0, 0, 1, 0.5, 0, 1], dtype=torch.float64)
    target = torch.cat([goal, torch.tensor([100.0, 40.0], dtype=torch.float64)])
    J = torch.randn(6, 3, generator=torch.Generator().manual_seed(0), dtype=torch.float64)
    offset = goal + torch.tensor([0.1, 0.2, 0.0, -0.2, 0.4, 0.2], dtype=torch.float64)
    predict = linear_predictor(J, offset)
    weighted, reference = visibility_weighted(
        predict, torch.tensor([100.0, 20.0], dtype=torch.float64), target
    )
    torch.testing.assert_close(reference, goal)
    u = torch.randn(4, 3, generator=torch.Generator().manual_seed(1), dtype=torch.float64)
    share = torch.tensor([1.0, 1, 1, 0.5, 0.5, 0.5], dtype=torch.float64)
    torch.testing.assert_close(weighted(u) - goal, share * (predict(u) - goal))
    # the same share when the part shows twice as much as at the target
    more, _ = visibility_weighted(predict, torch.tensor([100.0, 80.0], dtype=torch.float64), target)
    torch.testing.assert_close(more(u), weighted(u))
    with pytest.raises(ValueError, match="8 centroid features"):
        visibility_weighted(predict, torch.ones(2, dtype=torch.float64), goal)


def test_cloud_predictor_equals_the_se3nets_forward_on_each_control():
    # Algorithm 1's predictor encodes the cloud once; the SE3-Net run on the batch of
    # (cloud, control) pairs must give the same predicted points, gradient included
    torch.manual_seed(0)
    se3net = make_model("se3net", ModelConfig(num_masks=3, width=4, fc_width=16)).double().eval()
    cloud = torch.randn(3, 8, 12, dtype=torch.float64)
    cloud[2] = cloud[2].abs() + 0.5
    cloud[:, 0, :5] = 0.0
    valid = cloud[2] > 0
    controls = torch.randn(5, 7, dtype=torch.float64)
    batch = {"cloud": cloud.expand(5, -1, -1, -1), "control": controls}
    expected = (batch["cloud"] + se3net(batch)["flow"])[:, :, valid].flatten(1)
    predict = cloud_predictor(se3net, cloud, valid)
    torch.testing.assert_close(predict(controls), expected, rtol=1e-10, atol=1e-12)
    u = controls[:1].clone().requires_grad_(True)
    (grad,) = torch.autograd.grad(predict(u).sum(), u)
    u_batch = controls[:1].clone().requires_grad_(True)
    one = {"cloud": cloud[None], "control": u_batch}
    (expected_grad,) = torch.autograd.grad(
        (cloud[None] + se3net(one)["flow"])[:, :, valid].sum(), u_batch
    )
    torch.testing.assert_close(grad, expected_grad, rtol=1e-10, atol=1e-12)


def true_next_poses(poses: torch.Tensor, u: torch.Tensor, horizon: float = 0.1) -> torch.Tensor:
    """Part 1 turns about z at u0 rad/s and slides at (u1, u2) m/s; part 0 is still."""
    params = torch.zeros(len(u), 2, 6, dtype=poses.dtype)
    params[:, 1, 0:2] = horizon * u[:, 1:3]
    params[:, 1, 5] = horizon * u[:, 0]
    return compose(se3_from_params(params), poses)


@pytest.mark.slow
def test_backprop_is_2_jt_r_by_autograd_and_without_it():
    J = torch.tensor([[1.0, 2.0], [0.0, -1.0], [3.0, 0.5]], dtype=torch.float64)
    offset = torch.tensor([0.5, -1.0, 2.0], dtype=torch.float64)
    target = torch.tensor([1.0, 1.0, 1.0], dtype=torch.float64)
    expected = 2 * J.T @ (offset - target)  # dE/du at u = 0 of E = ‖J u + offset − y‖²
    differentiable = linear_predictor(J, offset)

    def opaque(controls):  # what autograd cannot follow, as the oracle's kinematics
        return differentiable(controls).detach()

    for predict in (differentiable, opaque):
        g, r = backprop_direction(predict, target, 2, fd_step=1e-3)
        assert torch.allclose(g, expected, atol=1e-6) and torch.allclose(r, offset - target)


def test_gn_and_bp_descend_on_a_trained_tiny_model():
    torch.manual_seed(0)
    transition = PoseTransition(ModelConfig(num_masks=2, fc_width=32, control_dim=3)).double()
    optimizer = torch.optim.Adam(transition.parameters(), lr=3e-3)
    for _ in range(400):
        poses = se3_from_params(0.3 * torch.randn(64, 2, 6, dtype=torch.float64))
        u = torch.randn(64, 3, dtype=torch.float64)
        predicted = compose(transition(poses, u), poses)
        loss = ((predicted - true_next_poses(poses, u)) ** 2).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    assert loss.item() < 1e-4
    transition.eval()
    for seed in range(5):
        g = torch.Generator().manual_seed(seed)
        poses = se3_from_params(0.3 * torch.randn(2, 6, generator=g, dtype=torch.float64))
        goal_control = torch.randn(1, 3, generator=g, dtype=torch.float64)
        target = true_next_poses(poses[None], goal_control)[0].flatten()
        predict = pose_predictor(transition, poses)
        for method in ("gn", "bp"):
            u, error = servo_command(predict, target, 3, ServoConfig(method=method))
            step = torch.as_tensor(0.05 * u)[None]
            with torch.no_grad():
                moved = torch.linalg.vector_norm(predict(step)[0] - target).item()
                truly = torch.linalg.vector_norm(
                    true_next_poses(poses[None], step)[0].flatten() - target
                )
                start = torch.linalg.vector_norm(poses.flatten() - target)
            assert moved < error, method
            assert truly < start, method  # the trained model's direction also helps in truth


class NanEncoder(nn.Module):
    """An encoder whose every output is NaN."""

    def __init__(self):
        super().__init__()
        self.config = ModelConfig(num_masks=2)

    def forward(self, cloud, joint_angles=None):
        poses, features = self.poses_alone(cloud)
        return poses, self.masks_of(features, cloud.shape[-2:])

    def poses_alone(self, cloud, joint_angles=None):
        return torch.full((cloud.shape[0], 2, 3, 4), float("nan")), [cloud]

    def masks_of(self, features, size):
        return torch.full((features[0].shape[0], 2, *size), float("nan"))


def encoder_servo_diagram(cloud: np.ndarray):
    """A PoseEncoderSystem (NaN encoder) and a PoseSpaceServo fed a fixed cloud."""
    transition = PoseTransition(ModelConfig(num_masks=2, fc_width=8, control_dim=7))
    builder = DiagramBuilder()
    encoder = builder.AddSystem(
        PoseEncoderSystem(NanEncoder(), camera_shape=cloud.shape[1:], stride=1)
    )
    servo = builder.AddSystem(PoseSpaceServo(LearnedPoseModel(transition), 7))
    builder.Connect(encoder.GetOutputPort("estimate"), servo.get_input_port())
    builder.ExportInput(encoder.get_input_port(), "cloud")
    builder.ExportOutput(servo.GetOutputPort("velocity_command"), "velocity")
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    diagram.get_input_port().FixValue(context, cloud)
    servo.set_target(servo.GetMyMutableContextFromRoot(context), np.tile(np.eye(3, 4), (2, 1, 1)))
    return diagram, context, servo


@pytest.mark.parametrize(
    "cloud, reason",
    [
        (np.stack([np.zeros((8, 8)), np.zeros((8, 8)), np.ones((8, 8))]), "not finite"),
        (np.zeros((3, 8, 8)), "camera frame lost"),
    ],
)
def test_bad_encoder_output_or_lost_frame_gives_zero_velocity(cloud, reason, caplog):
    diagram, context, servo = encoder_servo_diagram(cloud.astype(np.float32))
    simulator = Simulator(diagram, context)
    with caplog.at_level(logging.WARNING):
        simulator.AdvanceTo(0.2)
    np.testing.assert_array_equal(diagram.get_output_port().Eval(context), np.zeros(7))
    assert servo.faults >= 6
    assert any(reason in record.getMessage() for record in caplog.records)


def test_pose_encoder_system_decodes_masks_only_when_asked():
    """The update encodes the poses alone; the masks port decodes the estimate's own
    (subsampled) frame, from the update's features or, once another frame was encoded
    since, from the frame; a lost frame has zero masks."""
    network = make_model("se3posenet", ModelConfig(num_masks=3, width=4, fc_width=16)).encoder
    encoder = PoseEncoderSystem(network, camera_shape=(16, 16), stride=2)
    context = encoder.CreateDefaultContext()
    rng = np.random.default_rng(0)

    def random_cloud():
        xy = rng.normal(0, 0.2, (2, 16, 16))
        return np.concatenate([xy, rng.uniform(1, 2, (1, 16, 16))]).astype(np.float32)

    cloud, other = random_cloud(), random_cloud()
    with torch.no_grad():
        poses, masks = network.eval()(torch.from_numpy(cloud[:, ::2, ::2].copy())[None])
    decodes = []
    encoder.network.decoder.register_forward_hook(lambda *_: decodes.append(1))
    for encoded_since in (None, other):
        context.get_mutable_abstract_state(0).set_value(encoder.encode(cloud))
        if encoded_since is not None:
            encoder.encode(encoded_since)  # e.g. a target frame
        estimate = encoder.GetOutputPort("estimate").Eval(context)
        np.testing.assert_allclose(estimate.poses, poses[0].numpy(), atol=1e-6)
        assert not decodes  # encoding never decodes masks
        for _ in range(2):  # decoded once per estimate
            decoded = encoder.GetOutputPort("masks").Eval(context)
        np.testing.assert_allclose(decoded, masks[0].numpy(), atol=1e-6)
        assert len(decodes) == 1
        decodes.clear()
    lost = encoder.CreateDefaultContext()
    lost.get_mutable_abstract_state(0).set_value(encoder.encode(np.zeros_like(cloud)))
    assert not encoder.GetOutputPort("estimate").Eval(lost).ok
    decoded = encoder.GetOutputPort("masks").Eval(lost)
    assert decoded.shape == (3, 8, 8) and not decoded.any()


@pytest.mark.parametrize("coarse", [{"mask_stride": 2}, {"input_fold": 2}])
def test_pose_encoder_system_with_coarse_masks_gives_them_in_blocks(coarse):
    """A decoder at stride 2, or an input folded by 2: the estimate carries its masks on
    their own grid (for the centroid space, `servo.at_masks`), the masks port the same
    masks in 2x2 blocks at the network's input size (for the logger's per-point field)."""
    config = ModelConfig(num_masks=3, width=4, fc_width=16, **coarse)
    network = make_model("se3posenet", config).encoder
    encoder = PoseEncoderSystem(network, camera_shape=(20, 24), stride=2, with_masks=True)
    context = encoder.CreateDefaultContext()
    rng = np.random.default_rng(0)
    xy = rng.normal(0, 0.2, (2, 20, 24))
    cloud = np.concatenate([xy, rng.uniform(1, 2, (1, 20, 24))]).astype(np.float32)
    context.get_mutable_abstract_state(0).set_value(encoder.encode(cloud))
    estimate = encoder.GetOutputPort("estimate").Eval(context)
    with torch.no_grad():
        _, full = network.eval()(torch.from_numpy(cloud[:, ::2, ::2].copy())[None])
    assert estimate.cloud.shape == (3, 10, 12) and estimate.masks.shape == (3, 5, 6)
    np.testing.assert_allclose(estimate.masks, full[0, :, ::2, ::2].numpy(), atol=1e-6)
    np.testing.assert_allclose(encoder.GetOutputPort("masks").Eval(context), full[0], atol=1e-6)


def test_one_period_late_returns_each_job_one_period_after_whatever_the_timing():
    """The result at t is the job of t − P, computed with the result in force meanwhile;
    a run's first call (or one after a gap or a reset) computes its own job at once."""
    period, rng = 0.1, np.random.default_rng(0)

    def compute(job, in_force):
        time.sleep(rng.uniform(0, 0.01))
        return job, in_force

    late = OnePeriodLate(compute, period)
    a = ("a", None)
    assert late(0.0, "a") == a
    assert late(period, "b") == a  # the first job's result, held a second period
    assert late(2 * period, "c") == ("b", a)
    assert late(3 * period, "d") == ("c", ("b", a))
    assert late(5 * period, "e") == ("e", None)  # a gap: no job of t − P
    late.reset()
    assert late(6 * period, "f") == ("f", None)


def tiny_encoder_and_clouds(count: int):
    network = make_model("se3posenet", ModelConfig(num_masks=3, width=4, fc_width=16)).encoder
    rng = np.random.default_rng(1)
    clouds = [
        np.concatenate([rng.normal(0, 0.2, (2, 16, 16)), rng.uniform(1, 2, (1, 16, 16))]).astype(
            np.float32
        )
        for _ in range(count)
    ]
    return network, clouds


def test_a_pipelined_encoder_publishes_each_frame_one_period_late():
    network, clouds = tiny_encoder_and_clouds(4)
    period = 0.1
    encoder = PoseEncoderSystem(
        network, camera_shape=(16, 16), stride=2, period=period, pipelined=True
    )
    expected = [encoder.encode(cloud).poses for cloud in clouds]
    simulator = Simulator(encoder)
    context = simulator.get_mutable_context()
    published = []
    for k, cloud in enumerate(clouds):
        encoder.get_input_port().FixValue(context, cloud)
        simulator.AdvanceTo((k + 0.5) * period)  # the update at k·P sees cloud k
        published.append(encoder.GetOutputPort("estimate").Eval(context))
    for k, estimate in enumerate(published):
        frame = max(k - 1, 0)
        assert estimate.time == pytest.approx(frame * period)
        np.testing.assert_allclose(estimate.poses, expected[frame], atol=1e-6)


def test_a_joint_angle_encoder_reads_its_joint_state_port():
    """The "+JA" encoder's poses are its network's on (cloud, q) for the q of the
    joint_state input [q; v], and encoding without joint angles is refused."""
    network = make_model(
        "se3posenet_ja", ModelConfig(num_masks=3, width=4, fc_width=16, joint_dim=2)
    ).encoder
    with torch.no_grad():  # make the pose head depend on its inputs
        for parameter in network.poses.parameters():
            parameter.normal_(0, 0.3)
    _, clouds = tiny_encoder_and_clouds(1)
    period = 0.1
    encoder = PoseEncoderSystem(network, camera_shape=(16, 16), stride=2, period=period)
    simulator = Simulator(encoder)
    context = simulator.get_mutable_context()
    encoder.GetInputPort("point_cloud").FixValue(context, clouds[0])
    poses = []
    for k, q in enumerate(([0.3, -0.2], [0.5, 0.1])):
        encoder.GetInputPort("joint_state").FixValue(context, np.array(q + [9.0, 9.0]))
        simulator.AdvanceTo((k + 0.5) * period)  # the update at k·P sees this q
        poses.append(encoder.GetOutputPort("poses").Eval(context))
        small = torch.from_numpy(clouds[0][:, ::2, ::2].copy())[None]
        with torch.no_grad():
            expected = network.eval()(small, torch.tensor([q], dtype=torch.float32))[0]
        np.testing.assert_allclose(poses[-1], expected[0].numpy(), atol=1e-5)
    assert np.abs(poses[0] - poses[1]).max() > 1e-3
    with pytest.raises(ValueError, match="needs the joint angles"):
        encoder.encode(clouds[0])


class LinearPoseModel:
    """A pose model whose features move by `horizon` · u under a constant control u."""

    target_size, dtype, device = 2, torch.float64, torch.device("cpu")

    def __init__(self, horizon: float):
        self.horizon = horizon

    def problem(self, estimate, target):
        offset = torch.as_tensor(estimate.poses, dtype=self.dtype)
        return linear_predictor(self.horizon * torch.eye(2, dtype=self.dtype), offset), target


def servo_errors(lag: int, horizon: float | None, steps: int = 8) -> np.ndarray:
    """|x_k − goal| of a point x moving at the servo's command, the servo seeing x `lag`
    periods late (LinearPoseModel over a horizon of 2 periods)."""
    period = 1 / 30
    config = ServoConfig(speed="step", period=period, damping=1e-12)  # the exact GN step
    servo = PoseSpaceServo(LinearPoseModel(2 * period), 2, config, offset=0.0, horizon=horizon)
    simulator = Simulator(servo)
    context = simulator.get_mutable_context()
    servo.set_target(context, np.zeros(2))
    states = [np.array([0.02, -0.01])]
    for k in range(steps):
        seen = max(k - lag, 0)
        estimate = PoseEstimate(seen * period, True, "", states[seen])
        servo.get_input_port().FixValue(context, estimate)
        simulator.AdvanceTo((k + 0.5) * period)
        states.append(states[-1] + period * servo.GetOutputPort("velocity_command").Eval(context))
    return np.linalg.norm(states, axis=1)


def test_a_late_estimate_is_shifted_by_the_command_in_force_and_converges_as_a_fresh_one():
    """Gauss-Newton over a horizon of 2 periods halves the error every period; acting on
    a frame one period old, shifted by the command in force since (servo.shifted), it
    does too from the second step on; unshifted it overshoots and oscillates."""
    fresh = servo_errors(0, None)
    np.testing.assert_allclose(fresh[1:] / fresh[:-1], 0.5, rtol=1e-3)
    late = servo_errors(1, 2 / 30)
    np.testing.assert_allclose(late[3:] / late[2:-1], 0.5, rtol=1e-3)
    unshifted = servo_errors(1, 1e9)  # a horizon so long that the shift is ~0
    assert np.max(unshifted[3:] / unshifted[2:-1]) > 0.9


def test_shifted_adds_the_controls_applied_since_the_frame():
    J, offset = torch.tensor([[1.0, 2.0], [0.0, 3.0]]), torch.tensor([0.5, -1.0])
    predict = linear_predictor(J, offset)
    applied, controls = torch.tensor([0.2, -0.4]), torch.tensor([[1.0, 1.0], [0.0, -2.0]])
    moved = shifted(predict, applied, seconds=0.05, horizon=0.1)(controls)
    torch.testing.assert_close(moved, (controls + applied / 2) @ J.T + offset)
    assert shifted(predict, torch.zeros(2), 0.05, 0.1) is predict


def test_a_late_estimate_without_a_horizon_gives_zero_velocity(caplog):
    period = 1 / 30
    servo = PoseSpaceServo(LinearPoseModel(2 * period), 2, ServoConfig(period=period), 0.0)
    context = servo.CreateDefaultContext()
    servo.set_target(context, np.zeros(2))
    servo.get_input_port().FixValue(context, PoseEstimate(0.0, True, "", np.ones(2)))
    context.SetTime(period)
    with caplog.at_level(logging.WARNING):
        simulator = Simulator(servo, context)
        simulator.AdvanceTo(1.5 * period)
    np.testing.assert_array_equal(servo.GetOutputPort("velocity_command").Eval(context), 0.0)
    assert any("prediction horizon" in record.getMessage() for record in caplog.records)
    with pytest.raises(ValueError, match="prediction horizon"):
        ObservationSpaceServo(make_model("se3net", ModelConfig()), (8, 8), 1, pipelined=True)


def test_benchmark_tasks_lie_inside_the_box_the_data_covered():
    lower, upper = baxter_arm_limits()
    default = data_joint_box()  # the default generator: the limits less 0.5 rad
    np.testing.assert_allclose(default[0], lower + 0.5)
    np.testing.assert_allclose(default[1], upper - 0.5)
    low, high = data_joint_box({"motion": {"joint_range": 0.8}})
    neutral = np.array([0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0])  # baxter.yaml
    np.testing.assert_allclose(low, np.maximum(neutral - 0.8, lower + 0.5))
    np.testing.assert_allclose(high, np.minimum(neutral + 0.8, upper - 0.5))
    offset = np.radians(25)
    for task in benchmark_tasks(30, seed=1, box=(low, high)):
        start, goal = np.array(task.start), np.array(task.goal)
        assert np.all(goal >= low + offset - 1e-12) and np.all(goal <= high - offset + 1e-12)
        assert np.all(start >= low - 1e-12) and np.all(start <= high + 1e-12)
        np.testing.assert_allclose(np.abs(start - goal)[:6], offset)
    with pytest.raises(ValueError, match="does not fit in the joint box"):
        benchmark_tasks(1, box=data_joint_box({"motion": {"joint_range": 0.3}}))


def test_accepted_benchmark_tasks_are_drawn_on_from_the_same_stream():
    box = data_joint_box({"motion": {"joint_range": 0.8}})
    plain = benchmark_tasks(6, seed=2, box=box)
    assert benchmark_tasks(6, seed=2, box=box, accept=lambda q: True) == plain
    center = (box[0] + box[1]) / 2

    def s0_above_center(q):
        return q[0] > center[0]

    kept = benchmark_tasks(6, seed=2, box=box, accept=s0_above_center)
    assert all(s0_above_center(t.start) and s0_above_center(t.goal) for t in kept)
    drawn = benchmark_tasks(40, seed=2, box=box)  # the same stream, the rejects included
    assert kept == [t for t in drawn if s0_above_center(t.start) and s0_above_center(t.goal)][:6]
    with pytest.raises(ValueError, match="had their start and goal accepted"):
        benchmark_tasks(2, seed=2, box=box, accept=lambda q: False)


@pytest.fixture(scope="module")
def oracle_loop():
    return ServoLoop("oracle")


def test_oracle_servo_converges_from_25_degrees(oracle_loop):
    (task,) = benchmark_tasks(1, seed=3)
    result = oracle_loop.run(task, steps=100)
    assert np.abs(result.errors_deg[0]).max() == pytest.approx(25.0)
    assert result.success and not result.diverged
    assert result.final_error_deg.max() < 0.1


@pytest.mark.slow
@pytest.mark.parametrize(
    "checkpoint",
    [
        SHIPPED_CHECKPOINT,
        SHIPPED_CHECKPOINT.with_name("se3posenet_120x160_cpu.pt"),
        SHIPPED_CHECKPOINT.with_name("se3posenet_240x320_fold4_cpu.pt"),
    ],
    ids=["shipped", "120x160", "240x320_fold4"],
)
def test_shipped_se3posenet_brings_the_demo_task_home_in_the_centroid_space(checkpoint):
    """`make demo`'s task (benchmark task 0 in its data's joint box, 25° off on six joints):
    the shipped checkpoint (240×320, folded by 2) and the two others, each with the camera
    rendering at its input size, from the depth image alone, end every joint within the
    benchmark's 2.5° without diverging."""
    data = load_flow_model(checkpoint)[1].get("data_generator")
    (task,) = benchmark_tasks(1, seed=0, box=data_joint_box(data))
    config = ServoConfig(space="centroids", speed="step", controlled_joints=6)
    result = ServoLoop("gn", checkpoint, config=config).run(task, steps=200)
    assert np.abs(result.errors_deg[0][:6]).max() == pytest.approx(25.0)
    assert result.success and not result.diverged  # success: every joint within SUCCESS_DEG


@pytest.mark.slow
def test_shipped_pose_space_se3posenet_brings_the_demo_task_home_by_algorithm_2():
    """`make demo`: the shipped pose-space model (120×160, poses on their masks' mean
    points), Gauss-Newton on its own poses (the thesis's Algorithm 2) commanding its own
    step, ends every joint of the demo task within 2.5° without diverging."""
    data = load_flow_model(SHIPPED_POSE_SPACE_CHECKPOINT)[1].get("data_generator")
    (task,) = benchmark_tasks(1, seed=0, box=data_joint_box(data))
    config = ServoConfig(space="poses", speed="step", controlled_joints=6)
    result = ServoLoop("gn", SHIPPED_POSE_SPACE_CHECKPOINT, config=config).run(task, steps=200)
    assert np.abs(result.errors_deg[0][:6]).max() == pytest.approx(25.0)
    assert result.success and not result.diverged


def test_oracle_at_the_goal_commands_nothing(oracle_loop):
    (task,) = benchmark_tasks(1, seed=4)
    result = oracle_loop.run(ServoTask(task.goal, task.goal), steps=20)
    np.testing.assert_allclose(result.commanded_positions, np.tile(task.goal, (21, 1)), atol=1e-12)


def test_commands_never_leave_the_joint_limits(oracle_loop):
    lower, upper = baxter_arm_limits()
    start = (lower + upper) / 2
    start[3] = upper[3] - 0.05
    goal = start.copy()
    goal[3] = upper[3] + 0.4  # beyond the limit: the controller pushes into it
    result = oracle_loop.run(ServoTask(start.tolist(), goal.tolist()), steps=40)
    assert np.all(result.commanded_positions >= lower - 1e-12)
    assert np.all(result.commanded_positions <= upper + 1e-12)
    assert result.commanded_positions[-1, 3] == pytest.approx(upper[3])


def tiny_checkpoint(path, model: str, moving: bool = False, mask_stride: int = 1):
    """An untrained model at 60×80; `moving`: an SE3-Pose-Net's transition predicts motion
    (its zero-initialised last layer drawn at random), so that its servo moves the arm."""
    config = TrainConfig(model=model, resolution=(60, 80), width=4, fc_width=16, iterations=1)
    mcfg = ModelConfig(width=4, fc_width=16, mask_stride=mask_stride)
    with torch.random.fork_rng():
        torch.manual_seed(0)
        network = make_model(model, mcfg)
        if moving and model == "se3posenet":
            nn.init.normal_(network.transition.delta.out.weight, std=0.1)
    save_flow_model(path, network, None, 0, config, mcfg)
    return path


@pytest.mark.parametrize(
    "controller, space, pipelined",
    [
        ("gn", "poses", False),
        ("bp", "poses", False),
        ("obs", "poses", False),
        ("gn", "centroids", False),
        ("obs", "poses", True),
        ("gn", "centroids", True),
    ],
)
def test_learned_loops_run_and_log(controller, space, pipelined, tmp_path):
    model = "se3net" if controller == "obs" else "se3posenet"
    checkpoint = tiny_checkpoint(tmp_path / "model.pt", model, moving=pipelined)
    config = ServoConfig(space=space)
    loop = ServoLoop(
        controller, checkpoint, config=config, log_path=tmp_path / "log.mcap", pipelined=pipelined
    )
    (task,) = benchmark_tasks(1, seed=0)
    result = loop.run(task, steps=4)
    loop.close()
    if pipelined:  # the same run in a loop of its own: the threads' timing changes nothing
        assert np.abs(result.errors_deg[-1] - result.errors_deg[0]).max() > 0.1  # it moved
        again = ServoLoop(controller, checkpoint, config=config, pipelined=True).run(task, 4)
        np.testing.assert_array_equal(again.errors_deg, result.errors_deg)
    assert result.errors_deg.shape == (5, 7) and np.all(np.isfinite(result.errors_deg))
    assert np.isfinite(result.residuals[1:]).all()
    assert result.faults == 0
    # Algorithm 1's data association is timed apart, within its perception + control
    summary = result.summary()
    if controller == "obs" and pipelined:  # the association overlapped the networks
        assert summary["association_ms"] > 0 and summary["loop_hz_without_association"] is None
    elif controller == "obs":
        assert 0 < summary["association_ms"] < summary["controller_ms"]
        assert summary["loop_hz_without_association"] > summary["loop_hz"]
    else:
        assert summary["association_ms"] == 0
        assert summary["loop_hz_without_association"] == summary["loop_hz"]
    topics = LogReader(tmp_path / "log.mcap").topics()
    assert {"/servo/joint_error", "/servo/command", "/servo/residual"} <= set(topics)
    if controller != "obs":
        assert {"/servo/masks", "/servo/poses"} <= set(topics)
        _, last = list(LogReader(tmp_path / "log.mcap").messages("/servo/poses"))[-1]
        size = 8 * (12 if space == "poses" else 4)
        assert last["space"] == space and len(last["current"]) == len(last["target"]) == size


def test_the_mask_log_holds_the_cloud_on_the_masks_grid_labelled_by_mask(tmp_path):
    checkpoint = tiny_checkpoint(tmp_path / "model.pt", "se3posenet", mask_stride=2)
    loop = ServoLoop(
        "gn", checkpoint, config=ServoConfig(space="centroids"), log_path=tmp_path / "log.mcap"
    )
    loop.run(benchmark_tasks(1, seed=0)[0], 2)
    loop.close()
    estimate = loop.encoder.GetOutputPort("estimate").Eval(
        loop.encoder.GetMyContextFromRoot(loop.simulator.get_context())
    )
    _, message = list(LogReader(tmp_path / "log.mcap").messages("/servo/masks"))[-1]
    points = np.frombuffer(message.data, np.float32).reshape(-1, message.point_stride // 4)
    assert len(points) == 30 * 40  # the 60x80 cloud at the masks' stride 2
    grid = estimate.cloud[:, ::2, ::2]
    np.testing.assert_array_equal(points[:, :3], grid.reshape(3, -1).T)
    labels = points.view(np.uint16)[:, 6]
    np.testing.assert_array_equal(labels, np.argmax(estimate.masks, axis=0).reshape(-1))


@pytest.mark.parametrize("controller", ["oracle", "gn"])
def test_a_task_runs_as_in_a_fresh_loop_whatever_ran_before(controller, tmp_path):
    """Each run starts at t = 0: the second task of a loop ends exactly where a fresh
    loop's run of it ends, and the loop's log times keep increasing from run to run."""
    checkpoint = None
    if controller == "gn":
        checkpoint = tiny_checkpoint(tmp_path / "model.pt", "se3posenet", moving=True)
    config = ServoConfig(space="centroids")
    first, second = benchmark_tasks(2, seed=0)
    loop = ServoLoop(controller, checkpoint, config=config, log_path=tmp_path / "log.mcap")
    loop.run(first, 4)
    after = loop.run(second, 4)
    loop.close()
    fresh = ServoLoop(controller, checkpoint, config=config).run(second, 4)
    assert np.abs(fresh.errors_deg[-1] - fresh.errors_deg[0]).max() > 0.1  # it moved
    np.testing.assert_array_equal(after.errors_deg, fresh.errors_deg)
    times = [t for t, _ in LogReader(tmp_path / "log.mcap").messages("/servo/joint_error")]
    assert len(times) == 10 and np.all(np.diff(times) > 0)


def test_the_loop_renders_at_its_models_input_size(tmp_path):
    """The camera renders the 60×80 cloud the model sees, not 240×320 to subsample: the
    same rays, so the same cloud (edge pixels aside) and nearly the same poses."""
    checkpoint = tiny_checkpoint(tmp_path / "model.pt", "se3posenet")
    (task,) = benchmark_tasks(1, seed=0)
    estimates = []
    for at_model_size, shape, stride in [(True, (3, 60, 80), 1), (False, (3, 240, 320), 4)]:
        loop = ServoLoop("gn", checkpoint, render_at_model_size=at_model_size)
        context = loop._cloud_system.GetMyContextFromRoot(loop.simulator.get_context())
        assert loop._cloud.Eval(context).shape == shape and loop.encoder.stride == stride
        estimates.append(loop.encode_at(task.goal))
    small, subsampled = (e.cloud for e in estimates)
    assert small.shape == subsampled.shape == (3, 60, 80)
    assert (np.abs(small - subsampled).max(axis=0) > 1e-3).mean() < 0.01
    np.testing.assert_allclose(estimates[0].poses, estimates[1].poses, atol=2e-3)


def test_the_loop_renders_the_world_its_model_was_trained_on(tmp_path):
    network = make_model("se3posenet", ModelConfig(width=4, fc_width=16))
    config = TrainConfig(model="se3posenet", resolution=(60, 80), width=4, fc_width=16)
    path = tmp_path / "meshes.pt"
    save_flow_model(path, network, None, 0, config, network.config, {"visual_variant": "realistic"})
    meshes = ServoLoop("gn", path)
    plain = ServoLoop("gn", tiny_checkpoint(tmp_path / "plain.pt", "se3posenet"))
    assert meshes.scenario.visual_variant == "realistic"
    assert plain.scenario.visual_variant == "primitive"
    (task,) = benchmark_tasks(1, seed=0)
    clouds = [
        loop._cloud.Eval(loop._cloud_system.GetMyContextFromRoot(loop._scene_at(task.goal)))
        for loop in (meshes, plain)
    ]
    depth_differs = np.abs(clouds[0][2] - clouds[1][2]) > 0.01  # the same arm, other shapes
    assert 0.005 < depth_differs.mean() < 0.5


def seeing_checkpoint(path):
    """A tiny SE3-Pose-Net whose random pose and delta heads make its poses depend on the
    cloud (an identity-initialised one's do not)."""
    torch.manual_seed(0)
    network = make_model("se3posenet", ModelConfig(width=4, fc_width=16))
    for head in (network.encoder.poses.out, network.transition.delta.out):
        nn.init.normal_(head.weight, std=0.5)
    config = TrainConfig(model="se3posenet", resolution=(60, 80), width=4, fc_width=16)
    save_flow_model(path, network, None, 0, config, network.config)
    return path


def test_pose_sensitivity_reads_the_encoder_at_moved_joints(tmp_path):
    blind = ServoLoop("gn", tiny_checkpoint(tmp_path / "blind.pt", "se3posenet"))
    goals = [t.goal for t in benchmark_tasks(2, seed=3)]
    horizon = prediction_horizon()
    assert horizon == pytest.approx(2 / 30)  # the default generator: k = 2 frames at 30 fps
    # identity-initialised pose heads: the poses do not depend on the cloud at all
    zero = pose_sensitivity(blind, goals, horizon)
    assert zero.encoded.shape == (2, 7) and np.all(zero.encoded == 0)

    loop = ServoLoop("gn", seeing_checkpoint(tmp_path / "seeing.pt"))
    measured = pose_sensitivity(loop, goals, horizon, step=0.1)
    q = np.asarray(goals[1])
    by_hand = loop.encode_at(q + 0.1 * np.eye(7)[0]).poses - loop.encode_at(q).poses
    assert measured.encoded[1, 0] == pytest.approx(np.linalg.norm(by_hand), rel=1e-6)
    assert measured.encoded[:, 0].min() > 0  # the shoulder moves most of the arm's pixels
    assert np.all(np.abs(measured.cosine) <= 1 + 1e-9) and np.all(measured.ratio >= 0)
    assert set(measured.medians()) == {"encoded", "cosine", "ratio"}
    # encode_at is what the loop servoes to: the target poses of a task with that goal
    loop.run(ServoTask(goals[0], goals[0]), steps=0)
    target = loop.servo.GetOutputPort("target_poses").Eval(
        loop.servo.GetMyContextFromRoot(loop.simulator.get_context())
    )
    np.testing.assert_allclose(
        np.asarray(target).reshape(-1), loop.encode_at(goals[0]).poses.reshape(-1), rtol=1e-6
    )
    with pytest.raises(ValueError, match="no learned pose model"):
        pose_sensitivity(ServoLoop("oracle"), goals, horizon)


def test_encoder_bound_servoes_on_the_encoders_own_response(tmp_path):
    loop = ServoLoop("gn", seeing_checkpoint(tmp_path / "seeing.pt"))
    horizon = prediction_horizon()
    (task,) = benchmark_tasks(1, seed=2)
    errors = encoder_bound(loop, task, horizon, steps=3)
    assert errors.shape == (4, 7)
    np.testing.assert_allclose(errors[0], np.degrees(np.subtract(task.start, task.goal)))
    # each step moves the arm by at most u_max for one period, within the joint limits
    moved = np.linalg.norm(np.radians(np.diff(errors, axis=0)), axis=1)
    assert np.all(moved <= loop.config.max_speed * loop.config.period + 1e-9) and moved[0] > 0
    # the first step is the command for the encoder's finite-difference response
    q = np.asarray(task.start)
    p = torch.as_tensor(loop.encode_at(q).poses.reshape(-1), dtype=torch.float64)
    J = (
        torch.stack(
            [
                torch.as_tensor(loop.encode_at(q + 0.02 * e).poses.reshape(-1), dtype=torch.float64)
                - p
                for e in np.eye(7)
            ],
            1,
        )
        / 0.02
    )
    target = torch.as_tensor(loop.encode_at(task.goal).poses.reshape(-1), dtype=torch.float64)
    u, _ = servo_command(linear_predictor(horizon * J, p), target, 7, loop.config)
    np.testing.assert_allclose(np.radians(errors[1] - errors[0]), u * loop.config.period)
    # at the goal the residual is zero and the arm stays
    still = encoder_bound(loop, ServoTask(task.goal, task.goal), horizon, steps=2)
    assert np.all(still == 0)
    with pytest.raises(ValueError, match="no learned pose model"):
        encoder_bound(ServoLoop("oracle"), task, horizon)


def test_pose_transition_system_outputs_the_networks_prediction():
    transition, poses = random_transition(seed=1)
    transition = transition.float()
    system = PoseTransitionSystem(transition, period=0.1, offset=0.0)
    context = system.CreateDefaultContext()
    estimate = PoseEstimate(0.0, True, "", poses.float().numpy())
    system.GetInputPort("estimate").FixValue(context, estimate)
    control = np.linspace(-1, 1, 7)
    system.GetInputPort("control").FixValue(context, control)
    Simulator(system, context).AdvanceTo(0.05)
    with torch.no_grad():
        p = poses.float()[None]
        expected = compose(transition(p, torch.tensor(control, dtype=torch.float32)[None]), p)
    np.testing.assert_allclose(
        system.get_output_port().Eval(context), expected[0].numpy(), rtol=1e-5, atol=1e-6
    )


def test_flow_predictor_system_outputs_the_networks_flow_at_its_resolution():
    torch.manual_seed(0)
    model = make_model("se3net", ModelConfig(num_masks=3, width=4, fc_width=16)).eval()
    with torch.no_grad():  # transforms away from the identity, so that the flow is not 0
        model.se3.out.weight.normal_(0.0, 0.1)
    system = FlowPredictorSystem(model, (32, 48), stride=2, period=0.1)
    context = system.CreateDefaultContext()
    z = np.full((32, 48), 1.5, np.float32)
    v, u = np.mgrid[0:32, 0:48].astype(np.float32)
    cloud = np.stack([(u - 24) / 40 * z, (v - 16) / 40 * z, z])
    control = np.full(7, 0.3)
    system.GetInputPort("point_cloud").FixValue(context, cloud)
    system.GetInputPort("control").FixValue(context, control)
    Simulator(system, context).AdvanceTo(0.05)
    flow = system.get_output_port().Eval(context)
    batch = {
        "cloud": torch.from_numpy(np.ascontiguousarray(cloud[:, ::2, ::2]))[None],
        "control": torch.tensor(control, dtype=torch.float32)[None],
    }
    with torch.no_grad():
        expected = model(batch)["flow"][0].numpy()
    assert flow.shape == (3, 16, 24) and np.abs(expected).max() > 1e-3
    # the system's copy folds BatchNorm into the convs: the same flow to float rounding
    np.testing.assert_allclose(flow, expected, rtol=1e-5, atol=1e-6)


SERVO_SCRIPT = Path(__file__).resolve().parent.parent / "scripts" / "servo.py"


def run_servo(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, str(SERVO_SCRIPT), *args], capture_output=True, text=True, timeout=300
    )


@pytest.mark.slow
def test_servo_script_runs_one_task_and_writes_its_run_folder(tmp_path):
    (task,) = benchmark_tasks(1, seed=5)
    result = run_servo(
        "--controller", "oracle",
        "--start-q", ",".join(map(str, task.start)),
        "--goal-q", ",".join(map(str, task.goal)),
        "--steps", "120",
        "--out", str(tmp_path / "run"),
        "--json", str(tmp_path / "out.json"),
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "oracle/none task 0: final error (deg)" in result.stdout and " ok" in result.stdout
    (run,) = json.loads((tmp_path / "out.json").read_text())["oracle/none"]
    assert run["success"] and max(run["final_error_deg"]) < SUCCESS_DEG
    for name in ["config.json", "results.json", "metrics.csv", "table.md", "convergence.png"]:
        assert (tmp_path / "run" / name).exists(), name
    assert "/servo/joint_error" in LogReader(tmp_path / "run" / "oracle_none.mcap").topics()


def test_servo_table_averages_the_tasks_not_diverged_as_the_thesis_does():
    spec = importlib.util.spec_from_file_location("servo_script", SERVO_SCRIPT)
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    run = dict(loop_hz=30.0, controller_ms=10.0, association_ms=0.0, success=False)
    runs = [
        dict(run, mean_final_error_deg=40.0, final_error_deg=[80.0, 0.0], diverged=True),
        dict(run, mean_final_error_deg=1.0, final_error_deg=[1.5, 0.5], diverged=False),
    ]
    row = script.table({("gn", "camera_left"): runs}).splitlines()[-1].split(" | ")
    assert row[2:7] == ["20.50 ± 19.50", "80.00", "0/2", "1", "1.00"]
    (row,) = script.table({("gn", "none"): runs[:1]}).splitlines()[2:]
    assert row.split(" | ")[6] == "–"


def test_servo_script_rejects_bad_input(tmp_path):
    result = run_servo("--start-q", "0,0,0", "--goal-q", "0,0,0,0,0,0,0")
    assert result.returncode == 2 and "expected 7 comma-separated values" in result.stderr
    result = run_servo("--tasks", "1", "--controller", "obs")
    assert result.returncode == 2 and "--se3net-checkpoint" in result.stderr
    result = run_servo("--tasks", "1", "--checkpoint", str(tmp_path / "missing.pt"))
    assert result.returncode == 2 and "no such file" in result.stderr
    (tmp_path / "junk.pt").write_text("not a checkpoint")
    result = run_servo("--tasks", "1", "--checkpoint", str(tmp_path / "junk.pt"))
    assert result.returncode == 2 and "cannot read checkpoint" in result.stderr
    result = run_servo("--tasks", "1", "--controller", "gn", "bp", "--speed", "step")
    assert result.returncode == 2 and "--speed step needs Gauss-Newton" in result.stderr
    for flag in ("--sensitivity", "--encoder-bound"):
        result = run_servo("--tasks", "1", "--controller", "oracle", flag)
        assert result.returncode == 2 and f"{flag} needs" in result.stderr


@pytest.mark.slow
def test_servo_script_measures_the_pose_sensitivity_first(tmp_path):
    checkpoint = tiny_checkpoint(tmp_path / "model.pt", "se3posenet")
    result = run_servo(
        "--checkpoint", str(checkpoint), "--tasks", "2", "--steps", "2", "--sensitivity",
        "--json", str(tmp_path / "out.json"),
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "cosine, transition vs encoder" in result.stdout
    measured = json.loads((tmp_path / "out.json").read_text())["sensitivity"]
    assert measured["step_rad"] == 0.1 and measured["encoded"] == [0.0] * 7  # zero heads


@pytest.mark.slow
def test_servo_script_runs_the_encoder_bound_first(tmp_path):
    checkpoint = seeing_checkpoint(tmp_path / "model.pt")
    result = run_servo(
        "--checkpoint", str(checkpoint), "--tasks", "2", "--steps", "2", "--encoder-bound",
        "--out", str(tmp_path / "run"),
    )  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert "encoder bound (a perfect transition)" in result.stdout + result.stderr
    bound = json.loads((tmp_path / "run" / "results.json").read_text())["encoder_bound"]
    assert bound["tasks"] == 2 and len(bound["final_error_deg"]) == 2
    assert len(bound["per_joint_mean_deg"]) == 7 and 0 <= bound["successes"] <= 2
    assert (tmp_path / "run" / "convergence.png").exists()


@pytest.mark.parametrize("name", ["camera_moved", "camera_forward", "camera_left"])
def test_the_camera_moves_before_or_after_the_targets_are_seen(name):
    """camera_moved moves the running camera once the targets are seen, so they stay seen
    from the scenario's camera; camera_forward and camera_left (thesis 3.5.6) have targets
    and run alike seen from the moved one: 10 cm along the optical axis, or a 10 degree pan
    that leaves the camera where it was."""
    perturbation = PERTURBATIONS[name]
    loop = ServoLoop("oracle", None, perturbation=perturbation)
    (task,) = benchmark_tasks(1, seed=0)
    port = loop.station.GetOutputPort(f"{CAMERA}.X_WC")
    scenario = loop.scenario.cameras[CAMERA].X_PB.GetDeterministicValue()  # in the world
    loop.run(task, steps=1)
    running, target = (
        port.Eval(loop.station.GetMyContextFromRoot(context))
        for context in (loop.simulator.get_context(), loop._target_context)
    )
    p = perturbation
    moved = moved_camera_pose(
        scenario, p.camera_translation, p.camera_rotation_deg, p.camera_advance
    )
    assert running.IsNearlyEqualTo(moved, 1e-12)
    assert target.IsNearlyEqualTo(moved if perturbation.camera_before_targets else scenario, 1e-12)
    if name == "camera_forward":
        step = moved.translation() - scenario.translation()
        np.testing.assert_allclose(step, 0.10 * scenario.rotation().col(2), atol=1e-12)
    if name == "camera_left":
        np.testing.assert_allclose(moved.translation(), scenario.translation(), atol=1e-12)
        angle = np.degrees(np.arccos(scenario.rotation().col(2) @ moved.rotation().col(2)))
        assert 5 < angle <= 10 + 1e-9  # the optical axis turns by at most the pan


@pytest.mark.parametrize("name", ["camera_moved", "occlusion", "distractor", "depth_noise"])
def test_perturbations_change_what_the_camera_sees(name, tmp_path):
    checkpoint = tiny_checkpoint(tmp_path / "model.pt", "se3posenet")
    plain, perturbed = (
        ServoLoop("gn", checkpoint),
        ServoLoop("gn", checkpoint, perturbation=PERTURBATIONS[name]),
    )
    (task,) = benchmark_tasks(1, seed=0)
    clouds = []
    for loop in (plain, perturbed):
        result = loop.run(task, steps=3)
        assert np.all(np.isfinite(result.errors_deg)) and result.faults == 0
        context = loop._cloud_system.GetMyContextFromRoot(loop.simulator.get_context())
        clouds.append(loop._cloud.Eval(context))
    moved = np.abs(clouds[0][2] - clouds[1][2]) > 0.01
    assert moved.mean() > 0.005, f"{name} changed only {moved.mean():.2%} of the depth pixels"
