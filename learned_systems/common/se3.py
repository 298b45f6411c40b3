"""Batched SE(3) math in torch, differentiable everywhere (Rodrigues stable at θ = 0).

Transforms are (..., 3, 4) tensors [R | t]; points are (..., 3, N). Parameterisations
(`se3_from_params(params, kind)`):

  axis_angle  (6) translation 3 + axis-angle 3 (the thesis's default)
  quaternion  (7) translation 3 + quaternion 4 (w, x, y, z; normalised)
  euler       (6) translation 3 + roll, pitch, yaw (R = Rz(yaw) Ry(pitch) Rx(roll))
  affine     (12) translation 3 + 9 entries added to the identity (no orthogonality)
  pivot       (9) translation 3 + axis-angle 3 + pivot 3: a rotation about the pivot
                  point p, y = R (x − p) + p + t (thesis eq. 2.5)
  rotation_6d (9) translation 3 + two vectors added to R's first two columns e1, e2,
                  Gram-Schmidt-orthonormalised (not in the thesis: Zhou et al. 2019's
                  continuous representation; every 3- or 4-number one is discontinuous
                  somewhere on a full turn, such as a pole swinging through 360°)
"""

from __future__ import annotations

import torch

PARAMETER_SIZES = {
    "axis_angle": 6,
    "quaternion": 7,
    "euler": 6,
    "affine": 12,
    "pivot": 9,
    "rotation_6d": 9,
}
SMALL_ANGLE = 1e-4  # rad: below, Rodrigues' coefficients use their Taylor series


def skew(v: torch.Tensor) -> torch.Tensor:
    """(..., 3) -> (..., 3, 3) cross-product matrices."""
    x, y, z = v.unbind(-1)
    o = torch.zeros_like(x)
    return torch.stack([o, -z, y, z, o, -x, -y, x, o], dim=-1).reshape(*v.shape[:-1], 3, 3)


def axis_angle_to_matrix(axis_angle: torch.Tensor) -> torch.Tensor:
    """Rodrigues: R = I + a [w]x + b [w]x², a = sin θ / θ, b = (1 − cos θ) / θ²."""
    theta2 = (axis_angle * axis_angle).sum(-1, keepdim=True)
    small = theta2 < SMALL_ANGLE**2
    safe = torch.where(small, torch.ones_like(theta2), theta2)
    theta = safe.sqrt()
    a = torch.where(small, 1 - theta2 / 6, torch.sin(theta) / theta)
    b = torch.where(small, 0.5 - theta2 / 24, (1 - torch.cos(theta)) / safe)
    K = skew(axis_angle)
    eye = torch.eye(3, dtype=axis_angle.dtype, device=axis_angle.device)
    return eye + a[..., None] * K + b[..., None] * (K @ K)


def matrix_to_axis_angle(R: torch.Tensor) -> torch.Tensor:
    """The inverse of axis_angle_to_matrix for angles in [0, π) (via the quaternion)."""
    return quaternion_to_axis_angle(matrix_to_quaternion(R))


def quaternion_to_matrix(q: torch.Tensor) -> torch.Tensor:
    """(..., 4) quaternions (w, x, y, z), normalised first, -> rotation matrices."""
    q = q / q.norm(dim=-1, keepdim=True).clamp_min(1e-12)
    w, x, y, z = q.unbind(-1)
    return torch.stack(
        [
            1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
            2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
            2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y),
        ],
        dim=-1,
    ).reshape(*q.shape[:-1], 3, 3)  # fmt: skip


def matrix_to_quaternion(R: torch.Tensor) -> torch.Tensor:
    """Rotation matrices -> unit quaternions (w, x, y, z) with w >= 0 (Shepperd's method:
    the largest of the four candidates is computed first, for stability)."""
    m = R
    trace = m[..., 0, 0] + m[..., 1, 1] + m[..., 2, 2]
    candidates = torch.stack(
        [
            1 + trace,
            1 + m[..., 0, 0] - m[..., 1, 1] - m[..., 2, 2],
            1 - m[..., 0, 0] + m[..., 1, 1] - m[..., 2, 2],
            1 - m[..., 0, 0] - m[..., 1, 1] + m[..., 2, 2],
        ],
        dim=-1,
    )
    root = 0.5 * candidates.clamp_min(1e-12).sqrt()
    qw = torch.stack(
        [
            root[..., 0],
            (m[..., 2, 1] - m[..., 1, 2]) / (4 * root[..., 0]),
            (m[..., 0, 2] - m[..., 2, 0]) / (4 * root[..., 0]),
            (m[..., 1, 0] - m[..., 0, 1]) / (4 * root[..., 0]),
        ],
        -1,
    )
    qx = torch.stack(
        [
            (m[..., 2, 1] - m[..., 1, 2]) / (4 * root[..., 1]),
            root[..., 1],
            (m[..., 0, 1] + m[..., 1, 0]) / (4 * root[..., 1]),
            (m[..., 0, 2] + m[..., 2, 0]) / (4 * root[..., 1]),
        ],
        -1,
    )
    qy = torch.stack(
        [
            (m[..., 0, 2] - m[..., 2, 0]) / (4 * root[..., 2]),
            (m[..., 0, 1] + m[..., 1, 0]) / (4 * root[..., 2]),
            root[..., 2],
            (m[..., 1, 2] + m[..., 2, 1]) / (4 * root[..., 2]),
        ],
        -1,
    )
    qz = torch.stack(
        [
            (m[..., 1, 0] - m[..., 0, 1]) / (4 * root[..., 3]),
            (m[..., 0, 2] + m[..., 2, 0]) / (4 * root[..., 3]),
            (m[..., 1, 2] + m[..., 2, 1]) / (4 * root[..., 3]),
            root[..., 3],
        ],
        -1,
    )
    options = torch.stack([qw, qx, qy, qz], dim=-2)
    best = candidates.argmax(-1)
    q = torch.gather(options, -2, best[..., None, None].expand(*best.shape, 1, 4)).squeeze(-2)
    return q * torch.where(q[..., :1] < 0, -1.0, 1.0)


def quaternion_to_axis_angle(q: torch.Tensor) -> torch.Tensor:
    q = q / q.norm(dim=-1, keepdim=True)
    q = q * torch.where(q[..., :1] < 0, -1.0, 1.0)
    w, v = q[..., :1], q[..., 1:]
    s = v.norm(dim=-1, keepdim=True)
    small = s < SMALL_ANGLE
    angle = 2 * torch.atan2(s, w)
    scale = torch.where(small, 2 / w.clamp_min(1e-12), angle / torch.where(small, 1.0, s))
    return v * scale


def euler_to_matrix(rpy: torch.Tensor) -> torch.Tensor:
    """(..., 3) roll, pitch, yaw -> Rz(yaw) Ry(pitch) Rx(roll), Drake's RollPitchYaw."""
    r, p, y = rpy.unbind(-1)
    cr, sr, cp, sp, cy, sy = r.cos(), r.sin(), p.cos(), p.sin(), y.cos(), y.sin()
    return torch.stack(
        [
            cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,
            sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,
            -sp, cp * sr, cp * cr,
        ],
        dim=-1,
    ).reshape(*rpy.shape[:-1], 3, 3)  # fmt: skip


def rotation_6d_to_matrix(offsets: torch.Tensor) -> torch.Tensor:
    """(..., 6) offsets of R's first two columns from e1, e2 -> (..., 3, 3): the columns
    a1 = e1 + offsets[:3], a2 = e2 + offsets[3:], Gram-Schmidt-orthonormalised."""
    a1 = offsets[..., :3] + offsets.new_tensor([1.0, 0.0, 0.0])
    a2 = offsets[..., 3:] + offsets.new_tensor([0.0, 1.0, 0.0])
    b1 = torch.nn.functional.normalize(a1, dim=-1)
    b2 = torch.nn.functional.normalize(a2 - (b1 * a2).sum(-1, keepdim=True) * b1, dim=-1)
    return torch.stack([b1, b2, torch.linalg.cross(b1, b2)], dim=-1)


def se3_from_params(params: torch.Tensor, kind: str = "axis_angle") -> torch.Tensor:
    """(..., P) parameters -> (..., 3, 4) transforms; zeros give the identity (for the
    quaternion, [0, 0, 0, 1, 0, 0, 0] does)."""
    if kind not in PARAMETER_SIZES:
        raise ValueError(
            f"unknown SE(3) parameterisation {kind!r}; use one of {sorted(PARAMETER_SIZES)}"
        )
    if params.shape[-1] != PARAMETER_SIZES[kind]:
        raise ValueError(f"{kind} takes {PARAMETER_SIZES[kind]} parameters, not {params.shape[-1]}")
    t, rest = params[..., :3], params[..., 3:]
    if kind == "axis_angle":
        R = axis_angle_to_matrix(rest)
    elif kind == "quaternion":
        R = quaternion_to_matrix(rest)
    elif kind == "euler":
        R = euler_to_matrix(rest)
    elif kind == "rotation_6d":
        R = rotation_6d_to_matrix(rest)
    elif kind == "affine":
        R = torch.eye(3, dtype=params.dtype, device=params.device) + rest.reshape(
            *rest.shape[:-1], 3, 3
        )
    else:  # pivot: y = R (x - p) + p + t = R x + (p + t - R p)
        R = axis_angle_to_matrix(rest[..., :3])
        pivot = rest[..., 3:]
        t = t + pivot - (R @ pivot[..., None])[..., 0]
    return torch.cat([R, t[..., None]], dim=-1)


def compose(A: torch.Tensor, B: torch.Tensor) -> torch.Tensor:
    """A ∘ B: the transform x -> A (B x)."""
    R = A[..., :3] @ B[..., :3]
    t = (A[..., :3] @ B[..., 3:]) + A[..., 3:]
    return torch.cat([R, t], dim=-1)


def inverse(T: torch.Tensor) -> torch.Tensor:
    """The inverse of rigid transforms [R | t] -> [Rᵀ | −Rᵀ t]."""
    Rt = T[..., :3].transpose(-1, -2)
    return torch.cat([Rt, -(Rt @ T[..., 3:])], dim=-1)


def transform_points(T: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
    """(..., 3, 4) applied to (..., 3, N) points."""
    return T[..., :3] @ points + T[..., 3:]


def blend_transforms(points: torch.Tensor, masks: torch.Tensor, T: torch.Tensor) -> torch.Tensor:
    """The transform layer y_j = Σ_i m_ij (R_i x_j + t_i) on organized clouds.

    points (B, 3, H, W), masks (B, K, H, W), T (B, K, 3, 4) -> (B, 3, H, W). The masks are
    first folded into the transforms (a per-point blended [R | t], 12 numbers a point),
    so memory grows with 12·H·W rather than 3·K·H·W."""
    b, _, h, w = points.shape
    blended = torch.einsum("bkn,bkij->bijn", masks.flatten(2), T)  # (B, 3, 4, N)
    x = points.flatten(2)
    y = (blended[:, :, :3] * x[:, None]).sum(2) + blended[:, :, 3]
    return y.reshape(b, 3, h, w)
