"""Closed-loop visuomotor servoing of the Baxter's right arm (thesis 3.4 and 3.5.6).

`ServoLoop` builds one diagram — station → camera → point cloud → encoder → controller →
velocity command, with the MCAP logger and Meshcat optional — and runs servo tasks in it,
one after another (each task starts at t = 0 with the arm and the target reset, so that
its result does not depend on the tasks before it; the MCAP log's times run on):

  gn, bp   Algorithm 2 with a trained SE3-Pose-Net (Gauss-Newton or backprop direction),
           in its pose space or, with `ServoConfig.space = "centroids"`, in the space of
           its masks' centroids of the cloud
  obs      Algorithm 1 with a trained SE3-Net, given the simulator's data association
  oracle   Algorithm 2 on the true link poses and kinematics (the upper bound)

A task is a start and a goal configuration of the 7 right-arm joints; the target cloud is
rendered with the arm at the goal through the same camera path (noise included). The
thesis's benchmark (`benchmark_tasks`): 11 goals, each started 25° away on 6 joints.
Perturbations (thesis Table 3.2) change the scenario or the camera path (`PERTURBATIONS`).
"""

from __future__ import annotations

import copy
import dataclasses as dc
import time
from pathlib import Path

import numpy as np
import torch
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from diagrams.data_generation import (
    ArmMotionConfig,
    BaxterGenerator,
    DatasetConfig,
    arm_motion_bounds,
    full_positions,
)
from diagrams.ground_truth import add_goal_association, label_bodies
from diagrams.mcap_logging import (
    NAMES,
    NUMBERS,
    Stream,
    add_mcap_logger,
    encode_point_cloud,
    json_message,
    json_schema,
    json_stream,
)
from diagrams.model_assets import MODELS_DIR
from diagrams.scenarios import Scenario, load_scenario, with_model
from diagrams.sensors import DepthNoise, OrganizedPointCloud, subsampled_camera
from diagrams.station import make_station, moved_camera_pose
from diagrams.tasks import JointGoalError
from learned_systems.checkpoints import load_flow_model
from learned_systems.servo import ServoConfig, linear_predictor, servo_command
from learned_systems.systems import (
    KinematicPoseModel,
    LearnedPoseModel,
    ObservationSpaceServo,
    OraclePoseEncoder,
    PoseEncoderSystem,
    PoseEstimate,
    PoseSpaceServo,
)

CONTROLLERS = ("gn", "bp", "obs", "oracle")
SHIPPED_CHECKPOINT = MODELS_DIR / "checkpoints" / "se3posenet_cpu.pt"
"""The SE3-Pose-Net servoing in its masks' centroid space (models/checkpoints/README.md)."""
SHIPPED_POSE_SPACE_CHECKPOINT = MODELS_DIR / "checkpoints" / "se3posenet_posespace_cpu.pt"
"""The SE3-Pose-Net servoing in its own pose space, Algorithm 2 (models/checkpoints/README.md)."""
CAMERA = "camera0"
SUCCESS_DEG = 2.5
"""A task succeeds when every joint ends within this many degrees of the goal."""
THESIS_RATES_HZ = {"pose space": 30.0, "observation space": 10.0}
"""Thesis 3.5.6: control-loop rates on a GPU, including perception."""


@dc.dataclass
class Perturbation:
    """Changes to the scene or the camera path for one servoing condition (Table 3.2)."""

    camera_translation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """m, added to the camera's position (world frame)."""
    camera_advance: float = 0.0
    """m, added to the camera's position along its optical axis (forward)."""
    camera_rotation_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Roll-pitch-yaw (deg, world axes) composed onto the camera's orientation about its
    position: a yaw pans it, positive to the left."""
    camera_before_targets: bool = False
    """True: the camera is in its new pose from the start, so the targets are seen from it
    too (thesis 3.5.6's camera variations: a view unlike the training data's).
    False: it moves after the targets are seen, and every target in its frame is off."""
    occluder: bool = False
    """A 12 x 12 x 30 cm block between the camera and the arm."""
    distractor: bool = False
    """A 10 cm ball swinging through the view on a 50 cm rod."""
    depth_noise: str | None = None
    """'scaled' or 'unscaled' Gaussian depth noise (thesis Table 2.2) on every frame."""


PERTURBATIONS = {
    "none": Perturbation(),
    "camera_moved": Perturbation(
        camera_translation=(0.0, 0.05, 0.03), camera_rotation_deg=(0.0, 0.0, 3.0)
    ),
    "camera_forward": Perturbation(camera_advance=0.10, camera_before_targets=True),
    "camera_left": Perturbation(camera_rotation_deg=(0.0, 0.0, 10.0), camera_before_targets=True),
    "camera_right": Perturbation(camera_rotation_deg=(0.0, 0.0, -10.0), camera_before_targets=True),
    "occlusion": Perturbation(occluder=True),
    "distractor": Perturbation(distractor=True),
    "depth_noise": Perturbation(depth_noise="scaled"),
}
OCCLUDER_POSITION = (0.71, -0.32, 1.64)
"""m, world: 45% of the way from the benchmark goals' mean elbow and hand position to the
camera, so it hides part of the arm in most tasks."""
DISTRACTOR_PIVOT = (0.60, -0.38, 2.09)
"""m, world: 50 cm above a point 30% of the way from the arm's mean position to the camera,
so the ball swings across the view in front of the arm (±28 cm)."""
DISTRACTOR_START = 0.6  # rad


def perturbed_scenario(scenario: Scenario, perturbation: Perturbation) -> Scenario:
    """A copy of `scenario` with the perturbation's objects added (ServoLoop moves the
    camera, before or after the targets are seen as `camera_before_targets` says)."""
    scenario = copy.deepcopy(scenario)
    if perturbation.occluder:
        file = "package://structdyn/objects/occluder.sdf"
        scenario = with_model(scenario, "occluder", file, "occluder", OCCLUDER_POSITION)
    if perturbation.distractor:
        file = "package://structdyn/objects/swinging_ball.sdf"
        scenario = with_model(scenario, "swinging_ball", file, "pivot", DISTRACTOR_PIVOT)
        scenario.initial_positions["distractor_swing"] = DISTRACTOR_START
    return scenario


@dc.dataclass
class ServoTask:
    """Start and goal positions of the 7 right-arm joints (rad)."""

    start: list[float]
    goal: list[float]


def benchmark_tasks(
    count: int = 11,
    seed: int = 0,
    error_deg: float = 25.0,
    perturbed_joints: int = 6,
    box: tuple[np.ndarray, np.ndarray] | None = None,
    accept=None,
) -> list[ServoTask]:
    """The thesis's servo benchmark: `count` goals drawn uniformly inside `box` (lower,
    upper, rad: the joint positions the model's training data covered, `data_joint_box`;
    default the default generator's) shrunk by `error_deg` on every joint, each started
    `error_deg` away, with random signs, on the first `perturbed_joints` joints (the last,
    the wrist roll, barely changes the cloud), so that starts and goals lie in the box.
    `accept(q) -> bool`, when given, keeps only the tasks whose start and goal pass it
    (e.g. `arm_in_view`), drawing on (at most `ACCEPT_TRIES` per task) from the same
    stream."""
    lower, upper = data_joint_box() if box is None else box
    rng = np.random.default_rng(seed)
    offset = np.radians(error_deg)
    low, high = np.asarray(lower) + offset, np.asarray(upper) - offset
    if np.any(low > high):
        raise ValueError(
            f"a {error_deg} deg error does not fit in the joint box "
            f"{np.round(lower, 3)} .. {np.round(upper, 3)} rad"
        )
    tasks, tries = [], 0
    while len(tasks) < count:
        if tries == ACCEPT_TRIES * count:
            raise ValueError(
                f"only {len(tasks)} of {tries} tasks drawn had their start and goal accepted"
            )
        tries += 1
        goal = rng.uniform(low, high)
        start = goal.copy()
        start[:perturbed_joints] += offset * rng.choice([-1.0, 1.0], perturbed_joints)
        if accept is None or (accept(start) and accept(goal)):
            tasks.append(ServoTask(start.tolist(), goal.tolist()))
    return tasks


ACCEPT_TRIES = 50
"""Tasks `benchmark_tasks` draws per task asked for before it gives up on `accept`."""


def arm_in_view_test():
    """q_arm (7 rad) -> whether the scenario's camera sees the Baxter's lower forearm and
    hand whole (`BaxterGenerator.arm_in_view`), for `benchmark_tasks(accept=...)`."""
    return BaxterGenerator(DatasetConfig()).arm_in_view


def data_joint_box(
    generator: dict | None = None, scenario: str = "baxter"
) -> tuple[np.ndarray, np.ndarray]:
    """The box (lower, upper, rad) of driven-joint positions a data set covers, from its
    generator configuration (meta.json's `generator`, which checkpoints keep as
    `data_generator`); None: the default generator's (the joint limits less 0.5 rad)."""
    fields = {f.name for f in dc.fields(ArmMotionConfig)}
    motion = ArmMotionConfig(
        **{k: v for k, v in ((generator or {}).get("motion") or {}).items() if k in fields}
    )
    loaded = load_scenario(scenario)
    center = np.array([loaded.initial_positions.get(n, 0.0) for n in loaded.driver.joints])
    return arm_motion_bounds(motion, *baxter_arm_limits(scenario), center)


def data_visual_variant(generator: dict | None = None) -> str:
    """The visual variant a data set was rendered in, from its generator configuration (a
    checkpoint's `data_generator`; sets from before the option was added: 'primitive')."""
    return (generator or {}).get("visual_variant", DatasetConfig.visual_variant)


def baxter_arm_limits(scenario: str = "baxter") -> tuple[np.ndarray, np.ndarray]:
    """Position limits (rad) of the scenario's driven joints."""
    from pydrake.multibody.plant import MultibodyPlant

    from diagrams.station import add_plant

    builder = DiagramBuilder()
    loaded = load_scenario(scenario)
    plant: MultibodyPlant = add_plant(builder, loaded)[0]
    return position_limits([plant.GetJointByName(name) for name in loaded.driver.joints])


def position_limits(joints) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) position limits (rad) of single-dof joints."""
    return (
        np.array([j.position_lower_limits()[0] for j in joints]),
        np.array([j.position_upper_limits()[0] for j in joints]),
    )


def prediction_horizon(generator: dict | None = None) -> float:
    """s between the two frames of a training pair (k / fps of the data's generator
    settings, a checkpoint's `data_generator`; None: the default generator's): the span
    over which a transition trained on that data predicts a constant control's effect."""
    default = DatasetConfig()
    generator = generator or {}
    return generator.get("k", default.k) / generator.get("fps", default.fps)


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


@dc.dataclass
class ServoResult:
    """One task's run. errors_deg: (steps + 1, 7), q − q_goal at each control step;
    residuals: (steps + 1,) the controller's ‖r‖ (NaN before its first update)."""

    task: ServoTask
    errors_deg: np.ndarray
    residuals: np.ndarray
    commanded_positions: np.ndarray
    """(steps + 1, 7) rad: the driver's position targets (always within the joint limits)."""
    wall_seconds: float
    controller_seconds: float
    """Perception + control: the encoder's and the controller's updates (render included)."""
    faults: int
    association_seconds: float = 0.0
    """The part of controller_seconds spent on data association (Algorithm 1's)."""
    pipelined: bool = False
    """The networks ran beside the simulator (`ServoLoop(pipelined=True)`): the association
    overlapped them, so the loop's rate without it cannot be had by subtracting it."""

    @property
    def steps(self) -> int:
        return len(self.errors_deg) - 1

    @property
    def final_error_deg(self) -> np.ndarray:
        return np.abs(self.errors_deg[-1])

    @property
    def success(self) -> bool:
        return bool(np.all(self.final_error_deg < SUCCESS_DEG))

    @property
    def diverged(self) -> bool:
        """The arm ended further from the goal (largest joint error) than it started."""
        return bool(self.final_error_deg.max() > np.abs(self.errors_deg[0]).max())

    def summary(self) -> dict:
        return {
            "start": self.task.start,
            "goal": self.task.goal,
            "final_error_deg": self.final_error_deg.tolist(),
            "mean_final_error_deg": float(self.final_error_deg.mean()),
            "success": self.success,
            "diverged": self.diverged,
            "faults": self.faults,
            "steps": self.steps,
            "loop_hz": self.steps / self.wall_seconds,
            "controller_ms": 1e3 * self.controller_seconds / max(self.steps, 1),
            "association_ms": 1e3 * self.association_seconds / max(self.steps, 1),
            "loop_hz_without_association": None
            if self.pipelined and self.association_seconds > 0
            else self.steps / (self.wall_seconds - self.association_seconds),
        }


class ServoLoop:
    """A closed-loop servoing diagram (see the module doc), built once and reused by `run`.

    `checkpoint`: an SE3-Pose-Net (gn, bp) or SE3-Net (obs) checkpoint; unused by oracle.
    `scenario` given by name is rendered in the visual variant of the checkpoint's training
    data (`data_visual_variant`), so the model sees the world it learned; a `Scenario`
    object is used as it is.
    With `log_path`, the station's standard topics and the servo's (/servo/joint_error,
    /servo/command, /servo/residual, /servo/poses, /servo/masks) go to an MCAP file;
    images, clouds and masks every `log_image_period` s, the rest every control period.
    `arm_joints` are the plant's 7 driven joints, in the order of the tasks' positions.
    `pipelined` (gn, bp, obs): the network works on each frame in a worker thread while
    the simulator steps and renders the next, and the controller acts on it one control
    period late (`systems.OnePeriodLate`): the encoder for gn and bp, Algorithm 1's
    control law (its decoding of every control) for obs.
    `render_at_model_size` (gn, bp, obs): the camera renders at the network's input size
    (`subsampled_camera`), not at its own to be subsampled: the same rays, one pixel in
    stride² rendered. False renders the scenario's camera as it is and subsamples its
    cloud.
    """

    def __init__(
        self,
        controller: str,
        checkpoint: str | Path | None = None,
        *,
        scenario: str | Scenario = "baxter",
        perturbation: Perturbation | None = None,
        config: ServoConfig | None = None,
        device: str = "cpu",
        meshcat=None,
        log_path: str | Path | None = None,
        log_image_period: float = 1 / 30,
        pipelined: bool = False,
        render_at_model_size: bool = True,
    ):
        if controller not in CONTROLLERS:
            raise ValueError(f"controller must be one of {CONTROLLERS}, not {controller!r}")
        if pipelined and controller == "oracle":
            raise ValueError("the oracle has no network to pipeline")
        self.pipelined = pipelined
        if controller != "oracle" and checkpoint is None:
            raise ValueError(f"controller {controller!r} needs a checkpoint")
        self.controller = controller
        self.perturbation = perturbation or Perturbation()
        model = loaded = None
        if controller != "oracle":
            expected = ("se3net",) if controller == "obs" else ("se3posenet", "se3posenet_ja")
            model, loaded = load_flow_model(checkpoint, expected, device)
        base = load_scenario(scenario) if isinstance(scenario, str) else scenario
        if isinstance(scenario, str) and loaded is not None:
            base.visual_variant = data_visual_variant(loaded.get("data_generator"))
        self.scenario = perturbed_scenario(base, self.perturbation)
        if render_at_model_size and loaded is not None:
            camera = self.scenario.cameras[CAMERA]
            stride = self._stride(loaded, (camera.height, camera.width))
            self.scenario.cameras[CAMERA] = subsampled_camera(camera, stride)
        config = config or ServoConfig()
        self.config = dc.replace(
            config,
            method="bp" if controller == "bp" else "gn",
            space=config.space if controller in ("gn", "bp") else "poses",
        )
        period = self.config.period
        builder = DiagramBuilder()
        self.station = builder.AddSystem(make_station(self.scenario, meshcat))
        self.plant = self.station.GetSubsystemByName("plant")
        self._sensor = self.station.GetSubsystemByName(CAMERA)
        robot = self.station.robot_name
        joints = list(self.scenario.driver.joints)
        self._cloud, self._cloud_system = self._add_cloud_path(builder)
        self.joint_error = builder.AddSystem(JointGoalError(len(joints)))
        self.joint_error.set_name("joint_error")
        builder.Connect(
            self.station.GetOutputPort(f"{robot}.joint_state"), self.joint_error.get_input_port()
        )
        self.encoder = self.association = self.pose_model = None
        self._add_controller(builder, model, loaded, device)
        self.servo.set_name("servo")
        builder.Connect(
            self.servo.GetOutputPort("velocity_command"),
            self.station.GetInputPort(f"{robot}.velocity_command"),
        )
        self.logger = None
        if log_path is not None:
            self.logger = add_mcap_logger(
                builder,
                self.station,
                log_path,
                self.scenario,
                extra_streams=self._servo_streams(joints, log_image_period),
                image_period=log_image_period,
                state_period=period,
            )
        self.diagram = builder.Build()
        self.diagram.set_name(f"servo_{controller}")
        if self.logger is not None:
            self.logger.record_diagram(self.diagram)
        self.simulator = Simulator(self.diagram)  # initialized by each run
        self._target_context = self.diagram.CreateDefaultContext()
        self._hold = self.plant.GetDefaultPositions()
        self.arm_joints = [self.plant.GetJointByName(name) for name in joints]
        self._log_time = 0.0
        """s: where the next run's log times start (the last run's end, plus a period)."""
        self._camera_moved = self.perturbation.camera_before_targets
        if self._camera_moved:
            for context in (self.simulator.get_mutable_context(), self._target_context):
                self._move_camera(context)

    def _add_cloud_path(self, builder: DiagramBuilder):
        """(the point-cloud port the controllers see, the system that owns it): the
        station's, or with depth noise a DepthNoise -> OrganizedPointCloud pair."""
        station = self.station
        if not self.perturbation.depth_noise:
            return station.GetOutputPort(f"{CAMERA}.point_cloud"), station
        camera = self.scenario.cameras[CAMERA]
        noise = builder.AddSystem(
            DepthNoise(camera.width, camera.height, self.perturbation.depth_noise)
        )
        noise.set_name("depth_noise")
        info = station.GetSubsystemByName(f"{CAMERA}.point_cloud").camera_info
        to_cloud = builder.AddSystem(OrganizedPointCloud(info))
        to_cloud.set_name("noisy_point_cloud")
        builder.Connect(station.GetOutputPort(f"{CAMERA}.depth_image"), noise.get_input_port())
        builder.Connect(noise.get_output_port(), to_cloud.get_input_port())
        return to_cloud.get_output_port(), to_cloud

    def _add_controller(self, builder: DiagramBuilder, model, loaded, device) -> None:
        """Adds self.encoder (gn, bp, oracle), self.association (obs) and self.servo, from
        the loaded checkpoint's `model` and dict `loaded` (None for the oracle)."""
        station, period = self.station, self.config.period
        camera = self.scenario.cameras[CAMERA]
        shape = (camera.height, camera.width)
        horizon = prediction_horizon(loaded.get("data_generator")) if loaded else 2 * period
        if self.controller in ("gn", "bp"):
            stride = self._stride(loaded, shape)
            space = self.config.space
            self.encoder = builder.AddSystem(
                PoseEncoderSystem(
                    model.encoder,
                    camera_shape=shape,
                    stride=stride,
                    period=period,
                    device=device,
                    with_masks=space == "centroids",
                    pipelined=self.pipelined,
                )
            )
            self.encoder.set_name("pose_encoder")
            builder.Connect(self._cloud, self.encoder.GetInputPort("point_cloud"))
            if model.encoder.use_joints:
                builder.Connect(
                    station.GetOutputPort(f"{station.robot_name}.joint_state"),
                    self.encoder.GetInputPort("joint_state"),
                )
            dynamics = LearnedPoseModel(model.transition, device, space)
            num_controls = model.config.control_dim
        elif self.controller == "oracle":
            joints = list(self.scenario.driver.joints)
            bodies = label_bodies(self.plant, self.scenario.labelled_joints)
            self.kinematics = dynamics = KinematicPoseModel(self.plant, joints, bodies, horizon)
            self.encoder = builder.AddSystem(OraclePoseEncoder(self.kinematics, period))
            self.encoder.set_name("oracle_encoder")
            for port, source in [
                ("joint_state", f"{station.robot_name}.joint_state"),
                ("X_WC", f"{CAMERA}.X_WC"),
            ]:
                builder.Connect(station.GetOutputPort(source), self.encoder.GetInputPort(port))
            num_controls = len(joints)
        else:
            stride = self._stride(loaded, shape)
            self.association = add_goal_association(builder, station, self.scenario, CAMERA)
            self.servo = builder.AddSystem(
                ObservationSpaceServo(
                    model,
                    shape,
                    stride,
                    self.config,
                    device=device,
                    pipelined=self.pipelined,
                    horizon=horizon,
                )
            )
            builder.Connect(self._cloud, self.servo.GetInputPort("point_cloud"))
            builder.Connect(
                self.association.get_output_port(), self.servo.GetInputPort("target_points")
            )
            return
        self.pose_model = dynamics
        self.servo = builder.AddSystem(
            PoseSpaceServo(dynamics, num_controls, self.config, horizon=horizon)
        )
        builder.Connect(self.encoder.GetOutputPort("estimate"), self.servo.get_input_port())

    @staticmethod
    def _stride(checkpoint: dict, shape: tuple[int, int]) -> int:
        """The pixel stride from the camera's image to the model's training resolution."""
        trained = checkpoint["train_config"]["resolution"]
        if shape[0] % trained[0] or shape[0] // trained[0] != shape[1] // trained[1]:
            raise ValueError(f"the camera's {shape} is not a multiple of the model's {trained}")
        return shape[0] // trained[0]

    def _mask_stream(self, period: float) -> Stream:
        """/servo/masks: the points of the encoder's cloud on its masks' grid (every
        `ModelConfig.mask_grid_stride`-th, the points the centroid space weighs,
        `servo.at_masks`), each labelled with its arg-max mask."""
        stride = self.encoder.network.config.mask_grid_stride

        def encode(values, t_ns):
            estimate, masks = values
            if not estimate.ok:
                cloud, labels = np.zeros((3, 1, 1), np.float32), np.zeros((1, 1))
            else:
                cloud = estimate.cloud[:, ::stride, ::stride]
                labels = np.argmax(masks[:, ::stride, ::stride], axis=0)
            return encode_point_cloud(cloud, labels, CAMERA, t_ns)

        from foxglove_schemas_protobuf.PointCloud_pb2 import PointCloud

        return Stream(
            "/servo/masks",
            [self.encoder.GetOutputPort("estimate"), self.encoder.GetOutputPort("masks")],
            encode,
            PointCloud,
            period,
        )

    def _servo_streams(self, joints: list[str], image_period: float) -> list[Stream]:
        period = self.config.period
        streams = [
            json_stream(topic, port, title, encode, period, properties)
            for topic, port, title, encode, properties in [
                (
                    "/servo/joint_error",
                    self.joint_error.get_output_port(),
                    "structdyn.JointError",
                    lambda v: {"name": joints, "error_deg": np.asarray(v)},
                    {"name": NAMES, "error_deg": NUMBERS},
                ),
                (
                    "/servo/command",
                    self.servo.GetOutputPort("velocity_command"),
                    "structdyn.VelocityCommand",
                    lambda v: {"name": joints, "velocity": np.asarray(v)},
                    {"name": NAMES, "velocity": NUMBERS},
                ),
                (
                    "/servo/residual",
                    self.servo.GetOutputPort("residual_norm"),
                    "structdyn.Residual",
                    lambda v: {"residual_norm": float(np.asarray(v)[0])},
                    {"residual_norm": {"type": ["number", "null"]}},
                ),
            ]
        ]
        if isinstance(self.encoder, PoseEncoderSystem):
            streams.append(self._mask_stream(image_period))
        if isinstance(self.servo, PoseSpaceServo):

            def poses(values, t_ns):
                estimate, target = values
                current = self.pose_model.target(estimate) if estimate.ok else []
                return json_message(
                    {
                        "ok": estimate.ok,
                        "space": self.config.space,
                        "current": np.asarray(current, float).reshape(-1),
                        "target": np.asarray(target, float).reshape(-1),
                    }
                )

            streams.append(
                Stream(
                    "/servo/poses",
                    [
                        self.encoder.GetOutputPort("estimate"),
                        self.servo.GetOutputPort("target_poses"),
                    ],
                    poses,
                    json_schema(
                        "structdyn.ServoPoses",
                        {
                            "ok": {"type": "boolean"},
                            "space": {"type": "string"},
                            "current": NUMBERS,
                            "target": NUMBERS,
                        },
                    ),
                    period,
                )
            )
        return streams

    # ------------------------------------------------------------------ running tasks

    def encode_at(self, q_arm) -> PoseEstimate:
        """The pose encoder's estimate (gn, bp) of the scene with the arm at q_arm (7 rad)
        and the others at their defaults, seen through the controller's camera path (with
        its perturbations); the running simulation is not touched."""
        if not isinstance(self.encoder, PoseEncoderSystem):
            raise ValueError(f"controller {self.controller!r} has no pose encoder")
        target = self._scene_at(q_arm)
        cloud = self._cloud.Eval(self._cloud_system.GetMyContextFromRoot(target))
        if self.encoder.network.use_joints:
            return self.encoder.encode(cloud, joint_angles=np.asarray(q_arm, float))
        return self.encoder.encode(cloud)

    def _scene_at(self, q_arm):
        """The loop's spare context with the arm at q_arm (rad), the others held."""
        target = self._target_context
        self.plant.SetPositions(
            self.plant.GetMyMutableContextFromRoot(target),
            full_positions(self._hold, self.arm_joints, np.asarray(q_arm, float)),
        )
        return target

    def _set_target(self, context, goal: np.ndarray) -> None:
        """Shows the scene with the arm at the goal to the controller's perception."""
        servo_context = self.servo.GetMyMutableContextFromRoot(context)
        if self.controller in ("gn", "bp"):
            estimate = self.encode_at(goal)
            if not estimate.ok:
                raise RuntimeError(f"cannot encode the target: {estimate.reason}")
            self.servo.set_target(servo_context, self.pose_model.target(estimate))
            return
        target = self._scene_at(goal)
        if self.controller == "oracle":
            X_WC = self.station.GetOutputPort(f"{CAMERA}.X_WC").Eval(
                self.station.GetMyContextFromRoot(target)
            )
            self.kinematics.set_camera(X_WC)
            self.servo.set_target(servo_context, self.kinematics.poses_at(goal))
        else:
            station_target = self.station.GetMyContextFromRoot(target)
            X_CL = self.association.link_poses(
                self.station.GetOutputPort(f"{CAMERA}.X_WC").Eval(station_target),
                self.station.GetOutputPort("body_poses").Eval(station_target),
            )
            self.association.set_goal(self.association.GetMyMutableContextFromRoot(context), X_CL)

    def _move_camera(self, context) -> None:
        """Applies the perturbation's camera motion to the camera in `context` (root)."""
        sensor_context = self._sensor.GetMyMutableContextFromRoot(context)
        X_PB = self._sensor.GetX_PB(sensor_context)
        p = self.perturbation
        moved = moved_camera_pose(
            X_PB, p.camera_translation, p.camera_rotation_deg, p.camera_advance
        )
        self._sensor.SetX_PB(sensor_context, moved)

    def run(
        self, task: ServoTask, steps: int = 200, realtime: float = 0.0, on_step=None
    ) -> ServoResult:
        """Servos from task.start to task.goal for `steps` control periods; `on_step()`,
        when given, is called after each (a progress bar's update)."""
        start, goal = np.asarray(task.start, float), np.asarray(task.goal, float)
        if start.shape != (len(self.arm_joints),) or goal.shape != start.shape:
            raise ValueError(f"start and goal must hold {len(self.arm_joints)} joint positions")
        context = self.simulator.get_mutable_context()
        # Every run starts at t = 0, so that its result does not depend on the runs
        # before it (the control and physics events' phases, the depth noise's seeds);
        # the log's times go on from the last run's.
        context.SetTime(0.0)
        if self.logger is not None:
            self.logger.time_offset = self._log_time
        self._set_target(context, goal)
        if not self._camera_moved:  # once, after the first targets were seen
            self._move_camera(context)
            self._camera_moved = True
        plant_context = self.plant.GetMyMutableContextFromRoot(context)
        self.plant.SetPositions(plant_context, full_positions(self._hold, self.arm_joints, start))
        self.plant.SetVelocities(plant_context, np.zeros(self.plant.num_velocities()))
        driver = self.station.GetSubsystemByName("driver")
        driver.set_commanded_positions(driver.GetMyMutableContextFromRoot(context), start)
        self.joint_error.set_goal(self.joint_error.GetMyMutableContextFromRoot(context), goal)
        self.servo.reset(self.servo.GetMyMutableContextFromRoot(context))
        if isinstance(self.encoder, PoseEncoderSystem):
            self.encoder.reset()
        self.simulator.set_target_realtime_rate(realtime)
        self.simulator.Initialize()
        error_port = self.joint_error.get_output_port()
        residual_port = self.servo.GetOutputPort("residual_norm")
        commanded_port = self.station.GetOutputPort(f"{self.station.robot_name}.commanded_position")
        errors, residuals, commanded = [], [], []
        systems = [s for s in (self.encoder, self.servo) if s is not None]
        compute_before = sum(s.update_seconds for s in systems)
        faults_before = self.servo.faults
        association_before = self.servo.association_seconds
        period = self.config.period
        wall = time.perf_counter()
        for i in range(steps + 1):
            if i:
                self.simulator.AdvanceTo(i * period)
                if on_step is not None:
                    on_step()
            errors.append(np.array(error_port.Eval(self.joint_error.GetMyContextFromRoot(context))))
            residuals.append(float(residual_port.Eval(self.servo.GetMyContextFromRoot(context))[0]))
            commanded.append(
                np.array(commanded_port.Eval(self.station.GetMyContextFromRoot(context)))
            )
        wall = time.perf_counter() - wall
        self._log_time += (steps + 1) * period
        return ServoResult(
            task,
            np.array(errors),
            np.array(residuals),
            np.array(commanded),
            wall,
            sum(s.update_seconds for s in systems) - compute_before,
            self.servo.faults - faults_before,
            self.servo.association_seconds - association_before,
            self.pipelined,
        )

    def close(self) -> None:
        if self.logger is not None:
            self.logger.log.close()
