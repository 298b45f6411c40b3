"""SE(3) math against scipy and Drake, gradients, and the transform layer."""

import numpy as np
import pytest
import torch
from pydrake.math import RollPitchYaw
from scipy.spatial.transform import Rotation

from learned_systems.common import se3

F64 = torch.float64
RNG = np.random.default_rng(0)


def test_axis_angle_matches_scipy_and_round_trips():
    axes = RNG.normal(size=(64, 3))
    aa = axes / np.linalg.norm(axes, axis=1, keepdims=True) * RNG.uniform(0, 3.1, (64, 1))
    R = se3.axis_angle_to_matrix(torch.from_numpy(aa))
    np.testing.assert_allclose(R.numpy(), Rotation.from_rotvec(aa).as_matrix(), atol=1e-12)
    np.testing.assert_allclose(se3.matrix_to_axis_angle(R).numpy(), aa, atol=1e-9)


def test_rodrigues_is_stable_and_smooth_at_zero():
    tiny = torch.tensor([[1e-9, -2e-9, 3e-9], [0.0, 0.0, 0.0]], dtype=F64, requires_grad=True)
    R = se3.axis_angle_to_matrix(tiny)
    assert torch.isfinite(R).all()
    R.sum().backward()
    assert torch.isfinite(tiny.grad).all()
    # d/dω of R at 0 is the skew matrix: R ≈ I + [ω]x
    np.testing.assert_allclose(
        R[0].detach().numpy(), np.eye(3) + se3.skew(tiny[0]).detach().numpy(), atol=1e-15
    )


def test_quaternions_match_scipy_both_ways():
    q = RNG.normal(size=(64, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    R = se3.quaternion_to_matrix(torch.from_numpy(q))
    xyzw = np.roll(q, -1, axis=1)
    np.testing.assert_allclose(R.numpy(), Rotation.from_quat(xyzw).as_matrix(), atol=1e-12)
    back = se3.matrix_to_quaternion(R).numpy()
    np.testing.assert_allclose(back, q * np.sign(q[:, :1]), atol=1e-9)


def test_euler_is_drakes_roll_pitch_yaw():
    rpy = RNG.uniform(-3, 3, size=(16, 3))
    R = se3.euler_to_matrix(torch.from_numpy(rpy))
    for r, expected in zip(R.numpy(), rpy, strict=True):
        np.testing.assert_allclose(
            r, RollPitchYaw(expected).ToRotationMatrix().matrix(), atol=1e-12
        )


@pytest.mark.parametrize("kind", sorted(se3.PARAMETER_SIZES))
def test_zero_parameters_are_the_identity_and_gradients_check(kind):
    size = se3.PARAMETER_SIZES[kind]
    zero = torch.zeros(2, size, dtype=F64)
    if kind == "quaternion":
        zero[:, 3] = 1.0
    identity = torch.cat([torch.eye(3, dtype=F64), torch.zeros(3, 1, dtype=F64)], dim=1).expand(
        2, 3, 4
    )
    torch.testing.assert_close(se3.se3_from_params(zero, kind), identity)
    params = torch.from_numpy(RNG.normal(size=(3, size)) * 0.5).requires_grad_()
    assert torch.autograd.gradcheck(lambda p: se3.se3_from_params(p, kind), (params,))


def test_pivot_rotates_about_the_pivot():
    pivot = torch.tensor([0.3, -0.2, 1.0], dtype=F64)
    params = torch.cat(
        [torch.zeros(3, dtype=F64), torch.tensor([0.0, 0.0, 1.2], dtype=F64), pivot]
    )[None]
    T = se3.se3_from_params(params, "pivot")[0]
    torch.testing.assert_close(se3.transform_points(T, pivot[:, None])[:, 0], pivot)


def test_rotation_6d_is_orthonormal_and_follows_a_full_turn_continuously():
    offsets = torch.from_numpy(RNG.normal(size=(64, 6)))
    R = se3.rotation_6d_to_matrix(offsets)
    torch.testing.assert_close(R @ R.transpose(-1, -2), torch.eye(3, dtype=F64).expand(64, 3, 3))
    torch.testing.assert_close(torch.linalg.det(R), torch.ones(64, dtype=F64))
    # Rz(θ) over the whole turn from its columns (cos, sin, 0), (−sin, cos, 0) as offsets
    # from e1, e2, which are smooth in θ (the axis-angle (0, 0, θ) jumps from π to −π)
    theta = torch.linspace(-np.pi, np.pi, 721, dtype=F64)
    c, s, zero = torch.cos(theta), torch.sin(theta), torch.zeros_like(theta)
    offsets = torch.stack([c - 1, s, zero, -s, c - 1, zero], dim=-1)
    expected = torch.from_numpy(Rotation.from_euler("z", theta.numpy()[:, None]).as_matrix())
    torch.testing.assert_close(se3.rotation_6d_to_matrix(offsets), expected)


def test_compose_inverse_and_transform_points():
    A = se3.se3_from_params(torch.from_numpy(RNG.normal(size=(5, 6))))
    B = se3.se3_from_params(torch.from_numpy(RNG.normal(size=(5, 6))))
    x = torch.from_numpy(RNG.normal(size=(5, 3, 10)))
    torch.testing.assert_close(
        se3.transform_points(se3.compose(A, B), x),
        se3.transform_points(A, se3.transform_points(B, x)),
    )
    torch.testing.assert_close(se3.transform_points(se3.compose(se3.inverse(A), A), x), x)


def test_bad_parameter_shapes_are_named():
    with pytest.raises(ValueError, match="axis_angle takes 6 parameters, not 7"):
        se3.se3_from_params(torch.zeros(1, 7))
    with pytest.raises(ValueError, match="unknown SE"):
        se3.se3_from_params(torch.zeros(1, 6), "dual_quaternion")


def test_one_hot_masks_recover_each_rigid_motion_exactly():
    points = torch.from_numpy(RNG.normal(size=(2, 3, 6, 8)))
    masks = torch.zeros(2, 3, 6, 8, dtype=F64)
    masks[:, 0, :, :3], masks[:, 1, :, 3:6], masks[:, 2, :, 6:] = 1, 1, 1
    T = se3.se3_from_params(torch.from_numpy(RNG.normal(size=(2, 3, 6))))
    y = se3.blend_transforms(points, masks, T)
    for part, columns in enumerate([slice(0, 3), slice(3, 6), slice(6, 8)]):
        x = points[:, :, :, columns].flatten(2)
        expected = se3.transform_points(T[:, part], x).reshape(2, 3, 6, -1)
        torch.testing.assert_close(y[:, :, :, columns], expected)


def test_transform_layer_gradients():
    points = torch.randn(1, 3, 3, 4, dtype=F64)
    masks = torch.softmax(torch.randn(1, 2, 3, 4, dtype=F64), dim=1).requires_grad_()
    params = (0.3 * torch.randn(1, 2, 6, dtype=F64)).requires_grad_()
    assert torch.autograd.gradcheck(
        lambda m, p: se3.blend_transforms(points, m, se3.se3_from_params(p)), (masks, params)
    )
