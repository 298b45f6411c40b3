"""What a pose-space model sees of each arm joint: the encoded poses' response to each
joint (`pose_sensitivity`) and servoing on the encoder alone with a perfect transition
(`encoder_bound`), both run through a `ServoLoop`."""

from __future__ import annotations

import dataclasses as dc

import numpy as np
import torch

from learned_systems.visuomotor.loop import ServoLoop
from learned_systems.visuomotor.servo import linear_predictor, servo_command
from learned_systems.visuomotor.systems import (
    LearnedPoseModel,
    PoseEstimate,
)
from learned_systems.visuomotor.tasks import ServoTask, position_limits


@dc.dataclass
class PoseSensitivity:
    """How a pose-space model sees each arm joint, at C configurations: whether its pose
    space encodes every joint, and whether its transition predicts it. Arrays are (C, 7):
    `encoded`: ‖h_enc(x(q + δ e_j)) − h_enc(x(q))‖ over the K 3×4 poses for δ = `step` rad;
    `cosine`: cosine between that change and the transition's predicted change
    p ⊕ h_trans(p, (δ / horizon) e_j) − p; `ratio`: the predicted change's norm over the
    encoded one's. A rigid link turning by 0.1 rad moves its own 3×4 pose by ≈ 0.14."""

    step: float
    encoded: np.ndarray
    cosine: np.ndarray
    ratio: np.ndarray

    def medians(self) -> dict[str, list[float]]:
        return {
            name: np.median(getattr(self, name), axis=0).tolist()
            for name in ("encoded", "cosine", "ratio")
        }


def _encoded(loop: ServoLoop, q_arm: np.ndarray) -> tuple[PoseEstimate, np.ndarray]:
    """The loop's estimate with the arm at q_arm and its poses (12K,) float64; raises if
    the encoder gives none."""
    estimate = loop.encode_at(q_arm)
    if not estimate.ok:
        raise RuntimeError(f"cannot encode the arm at {q_arm.round(3)}: {estimate.reason}")
    return estimate, np.asarray(estimate.poses, np.float64).reshape(-1)


def encoded_response(
    loop: ServoLoop, q_arm, step: float
) -> tuple[PoseEstimate, np.ndarray, np.ndarray]:
    """(estimate, p (12K,), the change of p when each joint turns `step` rad (7, 12K)):
    the encoder's estimate and poses with the arm at q_arm (rad) and their forward
    differences, by rendering (`ServoLoop.encode_at`)."""
    q_arm = np.asarray(q_arm, float)
    estimate, p = _encoded(loop, q_arm)
    moved = [_encoded(loop, q_arm + step * e)[1] - p for e in np.eye(len(q_arm))]
    return estimate, p, np.array(moved)


def pose_sensitivity(
    loop: ServoLoop, configurations, horizon: float, step: float = 0.1
) -> PoseSensitivity:
    """Measures `PoseSensitivity` of a gn/bp loop's model at each configuration (7 rad)."""
    if not isinstance(loop.pose_model, LearnedPoseModel):
        raise ValueError(f"controller {loop.controller!r} has no learned pose model")
    encoded, cosine, ratio = [], [], []
    for q in np.asarray(configurations, float):
        base, p0, true = encoded_response(loop, q, step)
        predict = loop.pose_model.predictor(base)
        controls = torch.eye(len(q)) * (step / horizon)
        with torch.no_grad():
            predicted = predict(controls.to(loop.pose_model.device)).cpu().double().numpy() - p0
        true_norm = np.linalg.norm(true, axis=1)
        predicted_norm = np.linalg.norm(predicted, axis=1)
        encoded.append(true_norm)
        cosine.append((true * predicted).sum(1) / np.maximum(true_norm * predicted_norm, 1e-12))
        ratio.append(predicted_norm / np.maximum(true_norm, 1e-12))
    return PoseSensitivity(step, np.array(encoded), np.array(cosine), np.array(ratio))


def encoder_bound(
    loop: ServoLoop, task: ServoTask, horizon: float, steps: int = 200, step: float = 0.02
) -> np.ndarray:
    """How far a perfect transition would servo with this gn/bp loop's encoder: (steps + 1,
    7) deg, q − q_goal at each control period of a kinematic servo (no physics) whose
    prediction is the encoder's own response, p(q) + J u·horizon with J = ∂h_enc(x(q))/∂q
    by forward differences of `step` rad through the renderer (`encoded_response`), and whose
    command is the loop's (`servo_command` with its ServoConfig); the arm then moves by
    u·period, clipped to the joint limits. A pose space that cannot be servoed this way
    cannot be servoed by any transition learned on it."""
    if not isinstance(loop.pose_model, LearnedPoseModel):
        raise ValueError(f"controller {loop.controller!r} has no learned pose model")
    config, (lower, upper) = loop.config, position_limits(loop.arm_joints)
    q, goal = np.asarray(task.start, float), np.asarray(task.goal, float)
    target = torch.as_tensor(_encoded(loop, goal)[1])
    errors, initial = [q - goal], None
    for _ in range(steps):
        _, p, change = encoded_response(loop, q, step)
        J = torch.as_tensor(change.T / step)
        u, residual = servo_command(
            linear_predictor(horizon * J, torch.as_tensor(p)), target, len(q), config, initial
        )
        initial = residual if initial is None else initial
        q = np.clip(q + u * config.period, lower, upper)
        errors.append(q - goal)
    return np.degrees(np.array(errors))
