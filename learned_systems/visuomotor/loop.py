"""Closed-loop visuomotor servoing of the Baxter's right arm (thesis 3.4 and 3.5.6).

`ServoLoop` builds one diagram — station → camera → point cloud → encoder → controller →
velocity command, with the MCAP logger and Meshcat optional — and runs servo tasks in it,
one after another (each task starts at t = 0 with the arm and the target reset, so that
its result does not depend on the tasks before it; the MCAP log's times run on):

  gn, bp   Algorithm 2 with a trained SE3-Pose-Net (Gauss-Newton or backprop direction),
           in its pose space or, with `ServoConfig.space = "centroids"`, in the space of
           its masks' centroids of the cloud
  obs      Algorithm 1 with a trained SE3-Net, given the simulator's data association
  oracle   Algorithm 2 on the true link poses and kinematics (the upper bound), by
           Gauss-Newton or, with `ServoConfig.method = "bp"`, backprop

A task is a start and a goal configuration of the 7 right-arm joints; the target cloud is
rendered with the arm at the goal through the same camera path (noise included). The
thesis's benchmark (`tasks.benchmark_tasks`): 11 goals, each started 25° away on 6 joints.
Perturbations (thesis Table 3.2) change the scenario or the camera path (`tasks.PERTURBATIONS`).
"""

from __future__ import annotations

import dataclasses as dc
import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from diagrams.data.baxter import full_positions
from diagrams.logs.encoders import NAMES, NUMBERS, encode_point_cloud, json_message, json_schema
from diagrams.logs.mcap_logging import Stream, add_mcap_logger, json_stream
from diagrams.sim.ground_truth import add_goal_association, label_bodies
from diagrams.sim.model_assets import MODELS_DIR
from diagrams.sim.scenarios import Scenario, load_scenario
from diagrams.sim.sensors import DepthNoise, OrganizedPointCloud, subsampled_camera
from diagrams.sim.station import make_station, moved_camera_pose
from diagrams.sim.tasks import JointGoalError
from learned_systems.common.checkpoints import load_flow_model
from learned_systems.visuomotor.servo import ServoConfig
from learned_systems.visuomotor.systems import (
    KinematicPoseModel,
    LearnedPoseModel,
    ObservationSpaceServo,
    OraclePoseEncoder,
    PoseEncoderSystem,
    PoseEstimate,
    PoseSpaceServo,
)
from learned_systems.visuomotor.tasks import (
    SUCCESS_DEG,
    Perturbation,
    ServoTask,
    data_visual_variant,
    perturbed_scenario,
    prediction_horizon,
)

CONTROLLERS = ("gn", "bp", "obs", "oracle")
SHIPPED_CHECKPOINT = MODELS_DIR / "checkpoints" / "se3posenet_cpu.pt"
"""The SE3-Pose-Net servoing in its masks' centroid space (models/checkpoints/README.md)."""
SHIPPED_POSE_SPACE_CHECKPOINT = MODELS_DIR / "checkpoints" / "se3posenet_posespace_cpu.pt"
"""The SE3-Pose-Net servoing in its own pose space, Algorithm 2 (models/checkpoints/README.md)."""
CAMERA = "camera0"
THESIS_RATES_HZ = {"pose space": 30.0, "observation space": 10.0}
"""Thesis 3.5.6: control-loop rates on a GPU, including perception."""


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
            method=config.method
            if controller == "oracle"
            else "bp"
            if controller == "bp"
            else "gn",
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
