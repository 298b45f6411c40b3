"""Learned models and controllers as Drake LeafSystems (thesis 3.4, Algorithms 1 and 2).

Each system owns an inference copy of one torch module (`networks.for_inference`: eval
mode, BatchNorm folded into the convs, channels_last, on its `device`), runs it in a periodic
update at a fixed rate, and keeps the result in its state; output ports only read state.
Clouds arrive at the camera's resolution (3, H, W) and are subsampled by an integer
`stride` to the resolution the network was trained at (pixels are dropped, so the points
stay exact, as in `learned_systems.flow.datasets`).

  PoseEncoderSystem      point_cloud -> estimate (PoseEstimate), poses (K, 3, 4), masks
                         (the masks on demand, or in every estimate with `with_masks`)
  OraclePoseEncoder      joint_state, X_WC -> estimate with the true link poses
  PoseTransitionSystem   estimate, control -> next_poses (K, 3, 4)
  FlowPredictorSystem    point_cloud, control -> flow (3, h, w) (an SE3-Net or Flow model)
  PoseSpaceServo         estimate -> velocity_command (Algorithm 2, or its centroid space)
  ObservationSpaceServo  point_cloud, target_points -> velocity_command (Algorithm 1)

Controllers update SERVO_DELAY after the encoder's tick, so they act on the frame that was
just encoded (Drake evaluates simultaneous updates from the state before them). With
`pipelined`, the encoder (and Algorithm 1's servo, whose network runs in its control law)
runs its network on each frame in a worker thread while the simulator steps the physics and
renders the next frame, and publishes each frame's result one period late (`OnePeriodLate`):
on two cores, the network's time and the simulator's overlap instead of adding up.

Safety: a lost camera frame (too few valid points, or non-finite values) or a non-finite
network output gives a zero velocity command and a logged warning, never an exception; the
station's JointVelocityDriver clamps every position target to the joint limits.
"""

from __future__ import annotations

import copy
import dataclasses as dc
import logging
import math
import time
from concurrent.futures import Future, ThreadPoolExecutor

import numpy as np
import torch
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import LeafSystem

from learned_systems.flow.networks import for_inference
from learned_systems.visuomotor.servo import (
    SPACES,
    ServoConfig,
    centroid_features,
    centroid_predictor,
    cloud_predictor,
    mask_weights,
    pose_predictor,
    servo_command,
    shifted,
    visibility_weighted,
)

log = logging.getLogger(__name__)

SERVO_DELAY = 1e-4
"""s between an encoder's update and the controller's that reads it."""
MIN_VALID_FRACTION = 0.05
"""A frame with fewer valid depth pixels than this counts as lost."""


@dc.dataclass
class PoseEstimate:
    """What an encoder made of one frame. `poses` (K, 3, 4) and `cloud` (3, h, w, the
    subsampled input, camera frame, m) are None when not `ok`; `masks` (K, h, w, or the
    decoder's coarser grid for a `ModelConfig.mask_grid_stride` above 1) only come from an
    encoder system built `with_masks`; `joint_positions` (rad) only from the oracle."""

    time: float = float("nan")
    ok: bool = False
    reason: str = "no frame yet"
    poses: np.ndarray | None = None
    cloud: np.ndarray | None = None
    masks: np.ndarray | None = None
    joint_positions: np.ndarray | None = None


def frame_problem(cloud: np.ndarray) -> str | None:
    """Why a (3, h, w) cloud cannot be used, or None."""
    if not np.all(np.isfinite(cloud)):
        return "camera frame holds non-finite values"
    if np.mean(cloud[2] > 0) < MIN_VALID_FRACTION:
        return "camera frame lost (too few valid depth pixels)"
    return None


def subsample(cloud: np.ndarray, stride: int) -> np.ndarray:
    """Every `stride`-th pixel of a (3, H, W) cloud, contiguous float32."""
    return np.ascontiguousarray(np.asarray(cloud, np.float32)[:, ::stride, ::stride])


class _Warner:
    """Logs the first fault, then every 30th, with a count."""

    def __init__(self, name: str):
        self.name, self.count = name, 0

    def __call__(self, reason: str) -> None:
        self.count += 1
        if self.count == 1 or self.count % 30 == 0:
            log.warning("%s: %s (fault %d)", self.name, reason, self.count)


class OnePeriodLate:
    """`compute(job, in_force)` for each period's job in a worker thread, its result
    returned one period later: `__call__(t, job)` at t returns the result of the job
    submitted at t − `period` and submits `job`, with that result as `in_force` (the result
    the caller acts on while the job runs); with no job from t − period (a run's first
    step, or after `reset`) it computes `compute(job, None)` at once and returns it then and
    at t + period. Deterministic: what comes back at t depends only on the jobs, never on
    the threads' timing. The caller waits for a job only when it needs its result, so the
    job runs while the caller does other work (the simulator's physics and rendering)."""

    def __init__(self, compute, period: float):
        self._compute, self._period = compute, period
        self._worker = ThreadPoolExecutor(1, thread_name_prefix="one_period_late")
        self._pending: tuple[float, Future] | None = None

    def __call__(self, t: float, job):
        pending, self._pending = self._pending, None
        if pending is not None and math.isclose(pending[0], t - self._period, abs_tol=1e-9):
            result = pending[1].result()
            self._pending = (t, self._worker.submit(self._compute, job, result))
            return result
        if pending is not None:
            pending[1].result()  # a stale job (an earlier run's): let it finish, unused
        result = self._compute(job, None)
        done = Future()
        done.set_result(result)
        self._pending = (t, done)
        return result

    def reset(self) -> None:
        """Forgets the job in flight (a new run starts): the next call computes its own."""
        if self._pending is not None:
            self._pending[1].result()
        self._pending = None


class _Profiled(LeafSystem):
    """Keeps the wall-clock seconds and count of its updates (`update_seconds`, `updates`),
    a profile of the run, not part of the simulated state."""

    def __init__(self):
        super().__init__()
        self.update_seconds, self.updates = 0.0, 0

    def _timed(self, function, *args):
        start = time.perf_counter()
        result = function(*args)
        self.update_seconds += time.perf_counter() - start
        self.updates += 1
        return result

    def _declare_periodic_result(self, name: str, initial, period: float, offset: float, compute):
        """An abstract state holding `compute(context)` (timed), updated every `period` s from
        `offset`, and an output port `name` that reads it; returns the state's index."""
        index = self.DeclareAbstractState(AbstractValue.Make(initial))

        def update(context, state):
            state.get_mutable_abstract_state(index).set_value(self._timed(compute, context))

        self.DeclarePeriodicUnrestrictedUpdateEvent(period, offset, update)
        self.DeclareAbstractOutputPort(
            name,
            lambda: AbstractValue.Make(copy.deepcopy(initial)),
            lambda c, o: o.set_value(c.get_abstract_state(index).get_value()),
            prerequisites_of_calc={self.abstract_state_ticket(index)},
        )
        return index


class _CloudNetworkSystem(_Profiled):
    """A system running an inference copy of `network` (`networks.for_inference`, on
    `device`) on its `point_cloud` input (3, H, W), subsampled by `stride`."""

    def __init__(
        self,
        network: torch.nn.Module,
        camera_shape: tuple[int, int],
        stride: int,
        device: str | torch.device,
    ):
        super().__init__()
        self.device = torch.device(device)
        self.network = for_inference(network, self.device)
        self.stride = stride
        h, w = camera_shape
        self._cloud = self.DeclareAbstractInputPort(
            "point_cloud", AbstractValue.Make(np.zeros((3, h, w), np.float32))
        )


class PoseEncoderSystem(_CloudNetworkSystem):
    """point_cloud (3, H, W) -> estimate (PoseEstimate), poses (K, 3, 4), masks (K, h, w),
    by an SE3-Pose-Net encoder every `period` s. The update runs the encoder without its
    mask decoder; the masks port decodes the estimate's frame when it is evaluated (once
    per estimate: a logger's rate, not the controller's), from the conv features the
    update kept if they are that frame's, else from the frame; zeros for a lost frame.
    `with_masks`: every estimate carries its masks (for the centroid space's controller;
    a frame whose masks are not finite is then not ok). `pipelined`: each update renders
    its frame, hands it to a worker thread and publishes the estimate of the frame one
    period before (its `time` says which; `OnePeriodLate`); `reset` starts a new run.
    An encoder that also reads joint angles (the "+JA" variants, `encoder.use_joints`)
    has a `joint_state` input [q; v] (rad, rad/s) of its `config.joint_dim` joints."""

    def __init__(
        self,
        encoder: torch.nn.Module,
        *,
        camera_shape: tuple[int, int],
        stride: int,
        period: float = 1 / 30,
        offset: float = 0.0,
        device: str | torch.device = "cpu",
        with_masks: bool = False,
        pipelined: bool = False,
    ):
        super().__init__(encoder, camera_shape, stride, device)
        self.with_masks = with_masks
        self._late = OnePeriodLate(lambda job, _: self.encode(*job), period) if pipelined else None
        h, w = camera_shape
        k = encoder.config.num_masks
        self._joint_state = None
        if getattr(encoder, "use_joints", False):
            self._joint_state = self.DeclareVectorInputPort(
                "joint_state", 2 * encoder.config.joint_dim
            )
        self._estimate = self._declare_periodic_result(
            "estimate", PoseEstimate(), period, offset, self._encode_input
        )
        ticket = {self.abstract_state_ticket(self._estimate)}
        nan_poses = np.full((k, 3, 4), np.nan, np.float32)
        self.DeclareAbstractOutputPort(
            "poses",
            lambda: AbstractValue.Make(nan_poses.copy()),
            lambda c, o: o.set_value(
                nan_poses if self._read(c).poses is None else self._read(c).poses
            ),
            prerequisites_of_calc=ticket,
        )
        no_masks = np.zeros((k, h // stride, w // stride), np.float32)
        self.DeclareAbstractOutputPort(
            "masks",
            lambda: AbstractValue.Make(no_masks.copy()),
            lambda c, o: o.set_value(self._masks_of(self._read(c), no_masks)),
            prerequisites_of_calc=ticket,
        )
        self._warn = _Warner("PoseEncoderSystem")
        self._last_features: tuple[np.ndarray, list[torch.Tensor]] | None = None
        """(the cloud, its conv features) of the last encoding: a cache, not state."""

    def _read(self, context) -> PoseEstimate:
        return context.get_abstract_state(self._estimate).get_value()

    def encode(
        self, cloud: np.ndarray, t: float = float("nan"), joint_angles: np.ndarray | None = None
    ) -> PoseEstimate:
        """The estimate of one full-resolution cloud (3, H, W), with the arm's joint angles
        (rad) for a "+JA" encoder (ValueError without them); also encodes targets."""
        if (joint_angles is None) == (self._joint_state is not None):
            raise ValueError(
                "a +JA encoder needs the joint angles"
                if joint_angles is None
                else "this encoder reads no joint angles"
            )
        small = subsample(cloud, self.stride)
        problem = frame_problem(small)
        if problem is not None:
            return PoseEstimate(time=t, reason=problem)
        poses, features = self._poses_of(small, joint_angles)
        poses = poses[0].cpu().numpy()
        if not np.all(np.isfinite(poses)):
            return PoseEstimate(time=t, reason="encoder output is not finite")
        self._last_features = small, features
        if not self.with_masks:
            return PoseEstimate(t, True, "", poses, small)
        masks = self._decode(features, small, upsample=False)
        if not np.all(np.isfinite(masks)):
            return PoseEstimate(time=t, reason="encoder masks are not finite")
        return PoseEstimate(t, True, "", poses, small, masks)

    @torch.no_grad()
    def _poses_of(self, small: np.ndarray, joint_angles: np.ndarray | None = None):
        if joint_angles is not None:
            joint_angles = torch.as_tensor(joint_angles, dtype=torch.float32)[None]
            joint_angles = joint_angles.to(self.device)
        return self.network.poses_alone(torch.from_numpy(small)[None].to(self.device), joint_angles)

    def _masks_of(self, estimate: PoseEstimate, no_masks: np.ndarray) -> np.ndarray:
        """The masks (K, h, w) of an estimate's cloud; `no_masks` for a lost frame or
        non-finite masks (warned)."""
        if not estimate.ok:
            return no_masks
        if estimate.masks is not None:  # at the decoder's resolution: in blocks
            stride = self.network.config.mask_grid_stride
            if stride == 1:
                return estimate.masks
            blocks = estimate.masks.repeat(stride, axis=1).repeat(stride, axis=2)
            return np.ascontiguousarray(blocks[:, : no_masks.shape[1], : no_masks.shape[2]])
        cached = self._last_features
        if cached is not None and np.array_equal(cached[0], estimate.cloud):
            features = cached[1]
        else:
            with torch.no_grad():
                features = self.network.encoder(
                    torch.from_numpy(estimate.cloud)[None].to(self.device)
                )
        masks = self._decode(features, estimate.cloud)
        if not np.all(np.isfinite(masks)):
            self._warn("encoder masks are not finite")
            return no_masks
        return masks

    @torch.no_grad()
    def _decode(
        self, features: list[torch.Tensor], small: np.ndarray, upsample: bool = True
    ) -> np.ndarray:
        masks = self.network.masks_of(features, small.shape[-2:], upsample)[0]
        return masks.contiguous().cpu().numpy()

    def reset(self) -> None:
        """Starts a new run: a pipelined encoder forgets the frame in flight."""
        if self._late is not None:
            self._late.reset()

    def _encode_input(self, context) -> PoseEstimate:
        # timed with the rendering that the cloud's evaluation triggers
        cloud, t = self._cloud.Eval(context), context.get_time()
        q = None
        if self._joint_state is not None:
            q = self._joint_state.Eval(context)[: self.network.config.joint_dim].copy()
        job = (cloud, t, q)
        estimate = self.encode(*job) if self._late is None else self._late(t, job)
        if not estimate.ok:
            self._warn(estimate.reason)
        return estimate


class KinematicPoseModel:
    """The oracle's pose dynamics: true link poses X_CL (camera frame) from forward
    kinematics, and predictions p(q + u·horizon) for controls u (rad/s). For tests and as
    the controller's upper bound; it needs the joint positions, which a learned model never
    sees. Gauss-Newton only (no autograd through the kinematics)."""

    def __init__(self, plant, arm_joints: list[str], label_bodies: list[int], horizon: float):
        self.plant = plant
        self.context = plant.CreateDefaultContext()
        self.joints = [plant.GetJointByName(name) for name in arm_joints]
        self.bodies = [plant.get_body(BodyIndex(b)) for b in label_bodies]
        self.horizon = horizon
        self.target_size = 12 * len(self.bodies)
        """Numbers in `target`: the L poses' 3×4 entries."""
        self.device, self.dtype = torch.device("cpu"), torch.float64
        self.X_CW = np.eye(4)

    def set_camera(self, X_WC: RigidTransform) -> None:
        self.X_CW = X_WC.inverse().GetAsMatrix4()

    def poses_at(self, q_arm: np.ndarray) -> np.ndarray:
        """(L, 3, 4) X_CL of the labels' bodies at arm positions q_arm (label 0: the world)."""
        for joint, value in zip(self.joints, q_arm, strict=True):
            joint.set_angle(self.context, float(value))
        poses = [
            self.X_CW @ self.plant.EvalBodyPoseInWorld(self.context, body).GetAsMatrix4()
            for body in self.bodies
        ]
        return np.array(poses)[:, :3]

    def target(self, estimate: PoseEstimate) -> np.ndarray:
        """The controller's features of an estimate: its poses, flattened (12L,)."""
        return np.asarray(estimate.poses).reshape(-1)

    def problem(self, estimate: PoseEstimate, target: torch.Tensor):
        """(predictor, target) for the controller: the true poses' and the target poses."""
        return self.predictor(estimate), target

    def predictor(self, estimate: PoseEstimate):
        q = estimate.joint_positions

        def predict(controls: torch.Tensor) -> torch.Tensor:
            u = controls.detach().double().cpu().numpy()
            poses = [self.poses_at(q + self.horizon * row) for row in u]
            return torch.from_numpy(np.array(poses).reshape(len(u), -1))

        return predict


class LearnedPoseModel:
    """Algorithm 2's dynamics: a trained SE3-Pose-Net transition h_trans, predicting in
    `space` 'poses' (the next poses, 12K numbers) or 'centroids' (each mask's centroid of
    the moved cloud, 3K numbers; the estimates must carry masks, and the targets also
    hold the masks' weights, `servo.centroid_features`)."""

    def __init__(
        self, transition: torch.nn.Module, device: str | torch.device = "cpu", space="poses"
    ):
        if space not in SPACES:
            raise ValueError(f"space must be one of {SPACES}, not {space!r}")
        self.device, self.dtype = torch.device(device), torch.float32
        self.transition = for_inference(transition, self.device)
        self.space = space
        self.target_size = (12 if space == "poses" else 4) * transition.config.num_masks
        """Numbers in `target`: K 3×4 poses, or K centroids and K mask weights."""

    def _tensors(self, estimate: PoseEstimate, *names: str) -> list[torch.Tensor]:
        missing = [n for n in names if getattr(estimate, n) is None]
        if missing:
            raise ValueError(f"the {self.space} space needs estimates with {missing}")
        return [
            torch.from_numpy(np.asarray(getattr(estimate, n), np.float32)).to(self.device)
            for n in names
        ]

    def target(self, estimate: PoseEstimate) -> np.ndarray:
        """The controller's features of an estimate, flattened: its poses (12K,), or its
        masks' centroids of its cloud (3K, m) and the masks' weights (K, points)."""
        if self.space == "poses":
            return np.asarray(estimate.poses, np.float32).reshape(-1)
        cloud, masks = self._tensors(estimate, "cloud", "masks")
        return centroid_features(cloud, masks).cpu().numpy()

    def problem(self, estimate: PoseEstimate, target: torch.Tensor):
        """(predictor, target) for the controller at this estimate and the target
        features: in pose space `predictor` and the target poses; in the centroid space
        the centroid predictor weighted by how much of each mask is in view now and at the
        target (`servo.visibility_weighted`), and the target's centroids."""
        if self.space == "poses":
            return self.predictor(estimate), target
        poses, cloud, masks = self._tensors(estimate, "poses", "cloud", "masks")
        predict = centroid_predictor(self.transition, poses, cloud, masks)
        return visibility_weighted(predict, mask_weights(cloud, masks), target)

    def predictor(self, estimate: PoseEstimate):
        """f(u) at this estimate: the next poses (N, 12K), or the moved cloud's centroids
        (N, 3K) without the visibility weighting that `problem` adds."""
        if self.space == "poses":
            (poses,) = self._tensors(estimate, "poses")
            return pose_predictor(self.transition, poses)
        poses, cloud, masks = self._tensors(estimate, "poses", "cloud", "masks")
        return centroid_predictor(self.transition, poses, cloud, masks)


class OraclePoseEncoder(_Profiled):
    """joint_state, X_WC -> estimate with the true link poses X_CL (L, 3, 4)
    and the arm's joint positions, every `period` s: a perfect encoder."""

    def __init__(self, model: KinematicPoseModel, period: float = 1 / 30, offset: float = 0.0):
        super().__init__()
        self.model = model
        n = len(model.joints)
        self._joint_state = self.DeclareVectorInputPort("joint_state", 2 * n)
        self._X_WC = self.DeclareAbstractInputPort("X_WC", AbstractValue.Make(RigidTransform()))
        self._declare_periodic_result(
            "estimate", PoseEstimate(), period, offset, self._true_estimate
        )

    def _true_estimate(self, context) -> PoseEstimate:
        self.model.set_camera(self._X_WC.Eval(context))
        q = np.array(self._joint_state.Eval(context)[: len(self.model.joints)])
        poses = self.model.poses_at(q)
        return PoseEstimate(context.get_time(), True, "", poses, joint_positions=q)


class PoseTransitionSystem(_Profiled):
    """estimate (PoseEstimate), control (U, rad/s) -> next_poses = p ⊕ h_trans(p, u)
    (K, 3, 4; NaN while the estimate is not ok), every `period` s."""

    def __init__(
        self,
        transition: torch.nn.Module,
        period: float = 1 / 30,
        offset: float = SERVO_DELAY,
        device: str | torch.device = "cpu",
    ):
        super().__init__()
        self.model = LearnedPoseModel(transition, device)
        k, u = transition.config.num_masks, transition.config.control_dim
        self._estimate = self.DeclareAbstractInputPort(
            "estimate", AbstractValue.Make(PoseEstimate())
        )
        self._control = self.DeclareVectorInputPort("control", u)
        self._nan = np.full((k, 3, 4), np.nan, np.float32)
        self._declare_periodic_result("next_poses", self._nan, period, offset, self._predict)

    def _predict(self, context) -> np.ndarray:
        estimate = self._estimate.Eval(context)
        if not estimate.ok:
            return self._nan
        control = np.asarray(self._control.Eval(context))
        u = torch.as_tensor(control, dtype=torch.float32, device=self.model.device)[None]
        with torch.no_grad():
            flat = self.model.predictor(estimate)(u)[0]
        return flat.reshape(self._nan.shape).cpu().numpy()


class FlowPredictorSystem(_CloudNetworkSystem):
    """point_cloud (3, H, W), control (U) -> flow (3, h, w), m, camera frame: the motion a
    flow model (SE3-Net, Flow) predicts for the subsampled cloud, every `period` s."""

    def __init__(
        self,
        model: torch.nn.Module,
        camera_shape: tuple[int, int],
        stride: int,
        period: float = 1 / 30,
        offset: float = 0.0,
        device: str | torch.device = "cpu",
    ):
        super().__init__(model, camera_shape, stride, device)
        h, w = camera_shape
        self._control = self.DeclareVectorInputPort("control", model.config.control_dim)
        self._zero = np.zeros((3, h // stride, w // stride), np.float32)
        self._declare_periodic_result("flow", self._zero, period, offset, self._predict)
        self._warn = _Warner("FlowPredictorSystem")

    def _predict(self, context) -> np.ndarray:
        small = subsample(self._cloud.Eval(context), self.stride)
        problem = frame_problem(small)
        if problem is not None:
            self._warn(problem)
            return self._zero
        batch = {
            "cloud": torch.from_numpy(small)[None].to(self.device),
            "control": torch.as_tensor(
                np.asarray(self._control.Eval(context)), dtype=torch.float32, device=self.device
            )[None],
        }
        with torch.no_grad():
            flow = self.network(batch)["flow"][0].contiguous().cpu().numpy()
        if not np.all(np.isfinite(flow)):
            self._warn("flow model output is not finite")
            return self._zero
        return flow


class _GradientServo(_Profiled):
    """The shared loop of both controllers: every period, (predict, target) from the
    inputs, then u = servo_command(...). State: [u (U), ‖r‖, initial ‖r‖ (NaN until the
    first step)]. Outputs: velocity_command (U, rad/s), residual_norm (1).
    `association_seconds`: the part of `update_seconds` spent on data association (0 but
    for Algorithm 1; the thesis's ~10 Hz for Algorithm 1 excludes it). `pipelined`: the
    control law (`servo_command`) of each step's problem runs in a worker thread and its
    command is applied one period later (`OnePeriodLate`). A problem posed on a frame
    older than the step is shifted by the command in force since (`servo.shifted`), which
    needs `horizon`, the s over which the model predicts a constant control's effect."""

    def __init__(
        self,
        num_controls: int,
        config: ServoConfig,
        offset: float,
        pipelined: bool = False,
        horizon: float | None = None,
    ):
        super().__init__()
        config.validate()
        if horizon is not None and not horizon > 0:
            raise ValueError(f"horizon must be positive, not {horizon!r}")
        if pipelined and horizon is None:
            raise ValueError("a pipelined control law needs the model's prediction horizon")
        self.config, self.num_controls, self.horizon = config, num_controls, horizon
        self._late = OnePeriodLate(self._solve, config.period) if pipelined else None
        self.association_seconds = 0.0
        initial = np.concatenate([np.zeros(num_controls), [np.nan, np.nan]])
        self._state = self.DeclareDiscreteState(initial)
        self.DeclarePeriodicDiscreteUpdateEvent(config.period, offset, self._update)
        ticket = {self.xd_ticket()}
        self.DeclareVectorOutputPort(
            "velocity_command",
            num_controls,
            lambda c, o: o.SetFromVector(self._values(c)[:num_controls]),
            prerequisites_of_calc=ticket,
        )
        self.DeclareVectorOutputPort(
            "residual_norm",
            1,
            lambda c, o: o.SetFromVector(self._values(c)[num_controls : num_controls + 1]),
            prerequisites_of_calc=ticket,
        )
        self._warn = _Warner(type(self).__name__)

    def _values(self, context) -> np.ndarray:
        return context.get_discrete_state(self._state).value()

    @property
    def faults(self) -> int:
        """Steps so far that commanded zero because of a lost frame or a bad output."""
        return self._warn.count

    def reset(self, context) -> None:
        """Starts a new task: zero command, the decay reference (and a pipelined control
        law's step in flight) forgotten."""
        if self._late is not None:
            self._late.reset()
        value = np.concatenate([np.zeros(self.num_controls), [np.nan, np.nan]])
        context.get_mutable_discrete_state(self._state).SetFromVector(value)

    def _problem(self, context):
        """(predict, target) for this step, or a string saying why there is none."""
        raise NotImplementedError

    def _command(self, context) -> np.ndarray:
        n = self.num_controls
        value = self._values(context).copy()
        job = (self._problem(context), value[n + 1])
        if self._late is None:
            u, error, fault = self._solve(job)
        else:
            u, error, fault = self._late(context.get_time(), job)
        if fault is not None:
            self._warn(fault)
        value[:n] = u
        if error is not None:
            value[n] = error
            if np.isnan(value[n + 1]) and np.isfinite(error):
                value[n + 1] = error
        return value

    def _solve(self, job, in_force=None) -> tuple[np.ndarray, float | None, str | None]:
        """(u, ‖r‖ or None for no problem, the fault or None) of one step's (problem,
        initial ‖r‖): u = 0 for a problem that is a string (why there is none), for a
        failed solve (e.g. a singular system) and for non-finite numbers. `in_force`: a
        pipelined step's result in force while this one is solved (its u moves the arm
        for the period until this command applies)."""
        problem, initial = job
        n = self.num_controls
        if isinstance(problem, str):
            return np.zeros(n), None, problem
        predict, target = problem
        if in_force is not None:
            applied = torch.as_tensor(in_force[0], dtype=target.dtype, device=target.device)
            predict = shifted(predict, applied, self.config.period, self.horizon)
        try:
            u, error = servo_command(
                predict, target, n, self.config, None if np.isnan(initial) else float(initial)
            )
        except (RuntimeError, ValueError) as failure:
            return np.zeros(n), float("nan"), f"no command: {failure}"
        if not np.isfinite(error) or not np.all(np.isfinite(u)):
            return np.zeros(n), error, "network output is not finite"
        return u, error, None

    def _update(self, context, discrete_state):
        discrete_state.get_mutable_vector(self._state).SetFromVector(
            self._timed(self._command, context)
        )


class PoseSpaceServo(_GradientServo):
    """Algorithm 2: estimate (PoseEstimate) -> velocity_command driving the model's
    prediction to the target (set once per task from the encoded target cloud,
    `set_target`): the next poses to the target poses, or in a LearnedPoseModel's
    centroid space the moved cloud's mask centroids to the target's, each error weighted
    by how much of its mask is in view (`LearnedPoseModel.problem`). `model` is a
    LearnedPoseModel (or the oracle's KinematicPoseModel), whose `target_size` is the
    length of its flattened features (12K for poses, 4K for centroids and mask weights).
    An estimate of a frame whole periods older than the step (a pipelined encoder's) is
    acted on as the frame shifted by the command in force since (`servo.shifted`), over
    the model's prediction `horizon` (s); without one such an estimate is a fault."""

    def __init__(
        self,
        model,
        num_controls: int,
        config: ServoConfig | None = None,
        offset: float = SERVO_DELAY,
        horizon: float | None = None,
    ):
        super().__init__(num_controls, config or ServoConfig(), offset, horizon=horizon)
        self.model = model
        self._estimate = self.DeclareAbstractInputPort(
            "estimate", AbstractValue.Make(PoseEstimate())
        )
        self._target = self.DeclareAbstractState(AbstractValue.Make(np.zeros(0)))
        self.DeclareAbstractOutputPort(
            "target_poses",
            lambda: AbstractValue.Make(np.zeros(0)),
            lambda c, o: o.set_value(c.get_abstract_state(self._target).get_value()),
            prerequisites_of_calc={self.abstract_state_ticket(self._target)},
        )

    def set_target(self, context, target: np.ndarray) -> None:
        """The target features, e.g. `model.target` of the target cloud's estimate: poses
        p_T (K, 3, 4) or `servo.centroid_features` (4K,), any shape of the model's `target_size`
        numbers."""
        target, size = np.asarray(target), self.model.target_size
        if target.size != size or not np.all(np.isfinite(target)):
            raise ValueError(f"the target must be {size} finite numbers")
        context.get_mutable_abstract_state(self._target).set_value(target.reshape(-1).copy())

    def _problem(self, context):
        target = context.get_abstract_state(self._target).get_value()
        if target.size == 0:
            return "no target set"
        estimate = self._estimate.Eval(context)
        if not estimate.ok:
            return estimate.reason
        age = context.get_time() - estimate.time  # NaN for a frame of no time
        periods = round(age / self.config.period) if math.isfinite(age) else 0
        if periods > 0 and self.horizon is None:
            return f"an estimate {periods} period(s) old needs the model's prediction horizon"
        target = torch.as_tensor(target, dtype=self.model.dtype, device=self.model.device)
        predict, target = self.model.problem(estimate, target)
        if periods > 0:
            in_force = np.array(self._values(context)[: self.num_controls])  # a writable copy
            applied = torch.as_tensor(in_force, dtype=target.dtype, device=target.device)
            predict = shifted(predict, applied, periods * self.config.period, self.horizon)
        return predict, target


class ObservationSpaceServo(_GradientServo):
    """Algorithm 1: point_cloud (3, H, W) and target_points (3, H, W; where each point is at
    the goal — the simulator's data association, see diagrams.sim.ground_truth.GoalAssociation)
    -> velocity_command driving the SE3-Net's predicted next cloud to the target points.
    Evaluating target_points (the simulator's label render and rigid flow) is timed as
    `association_seconds`. `pipelined`: the SE3-Net's decoding of each step's controls and
    the Gauss-Newton step run in a worker thread, one period late (the conv encoding of
    the cloud stays in the update)."""

    def __init__(
        self,
        se3net: torch.nn.Module,
        camera_shape: tuple[int, int],
        stride: int,
        config: ServoConfig | None = None,
        offset: float = 0.0,
        device: str | torch.device = "cpu",
        pipelined: bool = False,
        horizon: float | None = None,
    ):
        super().__init__(
            se3net.config.control_dim, config or ServoConfig(), offset, pipelined, horizon
        )
        self.device = torch.device(device)
        self.model = for_inference(se3net, self.device)
        self.stride = stride
        h, w = camera_shape
        empty = AbstractValue.Make(np.zeros((3, h, w), np.float32))
        self._cloud = self.DeclareAbstractInputPort("point_cloud", empty)
        self._target = self.DeclareAbstractInputPort("target_points", empty.Clone())

    def _problem(self, context):
        cloud = subsample(self._cloud.Eval(context), self.stride)
        problem = frame_problem(cloud)
        if problem is not None:
            return problem
        start = time.perf_counter()
        target = subsample(self._target.Eval(context), self.stride)
        self.association_seconds += time.perf_counter() - start
        valid = torch.from_numpy(cloud[2] > 0).to(self.device)
        x = torch.from_numpy(cloud).to(self.device)
        target = torch.from_numpy(target).to(self.device)[:, valid].flatten()
        return cloud_predictor(self.model, x, valid), target
