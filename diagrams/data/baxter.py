"""Baxter arm motions for SE3-Nets and SE3-Pose-Nets: single- and multi-joint velocity
segments of the right arm in a joint box, optional clutter and moved cameras, rendered
with exact per-link ground truth.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.plant import (
    MultibodyPlant,
)
from pydrake.multibody.tree import BodyIndex
from pydrake.solvers import Solve
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from diagrams.data.common import (
    CLUTTER_MODEL,
    CLUTTER_OBJECTS,
    CLUTTER_SPAN,
    CLUTTER_SPREAD,
    ArmMotionConfig,
    DatasetConfig,
    RenderScene,
    body_names,
    dataset_meta,
    parked_pose,
    sequence_rng,
)
from diagrams.data.format import (
    DatasetError,
    DatasetMeta,
    depth_to_storage,
)
from diagrams.sim.scenarios import load_scenario, with_model
from diagrams.sim.station import (
    add_plant,
    body_link_labels,
    make_station,
    moved_camera_pose,
)

MIN_HAND_FRACTION = 0.0025
"""Of the image the arm's last link must cover to be in view (192 pixels at 320×240)."""


IN_VIEW_TRIES = 200
"""Configurations drawn for one in-view sample before the generator gives up."""


class ArmMotion:
    """Per-frame joint-velocity commands for the Baxter right arm (ArmMotionConfig)."""

    def __init__(
        self, config: ArmMotionConfig, rng, lower, upper, ik: ArmIk, dt: float, in_view=None
    ):
        """lower, upper: the box (rad) the joints stay in (`arm_motion_bounds`); in_view:
        q -> bool, the test random configurations must pass (None: all do)."""
        self.config, self.rng, self.ik, self.dt = config, rng, ik, dt
        self.lower, self.upper = lower, upper
        self.in_view = in_view
        self._velocity = np.zeros(len(lower))
        self._goal = None
        self._time_left = 0.0

    def random_configuration(self) -> np.ndarray:
        for _ in range(IN_VIEW_TRIES):
            q = self.rng.uniform(self.lower, self.upper)
            if self.in_view is None or self.in_view(q):
                return q
        raise DatasetError(
            f"no configuration of {IN_VIEW_TRIES} drawn in the joint box has the arm in view"
        )

    def _new_segment(self, q: np.ndarray) -> None:
        c, rng, n = self.config, self.rng, len(q)
        self._time_left = rng.uniform(*c.hold_range)
        self._goal = None
        if c.kind == "thesis" and rng.uniform() < 0.5:
            self._goal = self.ik.solve(q, self.random_configuration(), self.lower, self.upper)
            self._time_left = c.max_target_time
            return
        count = 1 if c.kind == "thesis" else rng.integers(1, c.max_joints + 1)
        p = None  # every joint alike
        if c.joint_weights is not None and c.kind == "thesis":
            p = np.asarray(c.joint_weights, float) / sum(c.joint_weights)
        joints = rng.choice(n, size=count, replace=False, p=p)
        self._velocity = np.zeros(n)
        self._velocity[joints] = rng.uniform(*c.speed_range, size=count) * rng.choice(
            [-1, 1], count
        )

    def command(self, q: np.ndarray) -> np.ndarray:
        """The velocity (rad/s) to hold for the next frame, from the current positions."""
        if self._time_left <= 0 or (
            self._goal is not None and np.max(np.abs(self._goal - q)) < 0.02
        ):
            self._new_segment(q)
        self._time_left -= self.dt
        if self._goal is not None:
            step = self.config.target_gain * (self._goal - q)
            fastest = np.max(np.abs(step))
            scale = min(1.0, self.config.target_speed / fastest) if fastest > 0 else 0.0
            return step * scale
        # Reflect off the shrunk limits so that the motion goes on.
        ahead = q + self.dt * self._velocity
        leaving = ((ahead > self.upper) & (self._velocity > 0)) | (
            (ahead < self.lower) & (self._velocity < 0)
        )
        self._velocity[leaving] *= -1
        return self._velocity.copy()


def arm_motion_bounds(
    config: ArmMotionConfig, lower: np.ndarray, upper: np.ndarray, center: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The box (rad) the data's joints stay in: the limits less `limit_margin`, and within
    `joint_range` of `center` (the scenario's initial positions) when that is set."""
    low, high = lower + config.limit_margin, upper - config.limit_margin
    if config.joint_range is not None:
        low = np.maximum(low, center - config.joint_range)
        high = np.minimum(high, center + config.joint_range)
    if np.any(low >= high):
        raise DatasetError(
            f"no room to move: joint box {np.round(low, 3)} .. {np.round(high, 3)} rad"
        )
    return low, high


def full_positions(hold: np.ndarray, arm_joints: list, q_arm: np.ndarray) -> np.ndarray:
    """The plant's positions: `hold` with the arm joints set to q_arm."""
    q = hold.copy()
    for joint, value in zip(arm_joints, q_arm, strict=True):
        q[joint.position_start()] = value
    return q


class ArmIk:
    """Position IK for the Baxter right gripper point: the joints that put it where a
    random reachable configuration puts it, starting from the current joints."""

    def __init__(self, plant: MultibodyPlant, arm_joints: list, hold: np.ndarray):
        self.plant, self.arm, self.hold = plant, arm_joints, hold
        self.context = plant.CreateDefaultContext()
        self.gripper = plant.GetFrameByName("right_gripper")

    def _full(self, q_arm: np.ndarray) -> np.ndarray:
        return full_positions(self.hold, self.arm, q_arm)

    def solve(self, q_now, q_sample, lower, upper) -> np.ndarray:
        self.plant.SetPositions(self.context, self._full(q_sample))
        target = self.plant.CalcPointsPositions(
            self.context, self.gripper, np.zeros(3), self.plant.world_frame()
        ).ravel()
        ik = InverseKinematics(self.plant, with_joint_limits=False)
        ik.AddPositionConstraint(
            self.gripper, np.zeros(3), self.plant.world_frame(), target - 0.01, target + 0.01
        )
        q = ik.q()
        low, high = self.hold.copy(), self.hold.copy()
        for joint, lo, hi in zip(self.arm, lower, upper, strict=True):
            low[joint.position_start()], high[joint.position_start()] = lo, hi
        ik.prog().AddBoundingBoxConstraint(low, high, q)
        result = Solve(ik.prog(), self._full(q_now))
        if not result.is_success():
            return np.asarray(q_sample)  # the sample itself reaches the target
        solution = result.GetSolution(q)
        return np.array([solution[j.position_start()] for j in self.arm])


class BaxterGenerator:
    """Generates Baxter right-arm sequences in one process."""

    def __init__(self, config: DatasetConfig):
        self.config = config
        scenario = load_scenario("baxter")
        scenario.visual_variant = config.visual_variant
        self.scenario = scenario
        builder = DiagramBuilder()
        plant, scene_graph = add_plant(
            builder, with_model(scenario, "clutter", CLUTTER_MODEL) if config.clutter else scenario
        )
        self.scene = RenderScene(builder, plant, scene_graph, scenario.cameras["camera0"])
        self.arm = [plant.GetJointByName(n) for n in scenario.driver.joints]
        self.clutter = []
        if config.clutter:
            model = plant.GetModelInstanceByName("clutter")
            self.clutter = [plant.GetBodyByName(name, model) for name in CLUTTER_OBJECTS]
        self._context = plant.CreateDefaultContext()
        for i, body in enumerate(self.clutter):
            plant.SetFreeBodyPose(self._context, body, parked_pose(i))
        self.hold = plant.GetPositions(self._context)
        self.lower, self.upper = arm_motion_bounds(
            config.motion,
            np.array([j.position_lower_limits()[0] for j in self.arm]),
            np.array([j.position_upper_limits()[0] for j in self.arm]),
            np.array([scenario.initial_positions.get(j.name(), 0.0) for j in self.arm]),
        )
        ik_plant, ik_arm = plant, self.arm
        if config.clutter:  # IK without the clutter's free bodies: the same motions
            ik_plant, _ = add_plant(DiagramBuilder(), scenario)
            ik_arm = [ik_plant.GetJointByName(n) for n in scenario.driver.joints]
        self.ik = ArmIk(ik_plant, ik_arm, ik_plant.GetDefaultPositions())
        self.station = make_station(scenario) if config.dynamics == "physics" else None
        self._link_of_body = np.array(body_link_labels(plant, scenario.labelled_joints))
        self._last_link = int(self._link_of_body.max())

    def meta(self) -> DatasetMeta:
        plant = self.scene.plant
        labels = body_link_labels(plant, self.scenario.labelled_joints)
        names = body_names(plant)
        return dataset_meta(
            self.config,
            "baxter",
            self.scene.info,
            [j.name() for j in self.arm],
            [f"{j.name()}_velocity" for j in self.arm],
            names,
            labels,
        )

    def _full(self, q_arm, hold=None):
        return full_positions(self.hold if hold is None else hold, self.arm, q_arm)

    def clutter_positions(self, rng, q_arm: np.ndarray) -> np.ndarray:
        """The plant's positions at q_arm with 0..config.clutter clutter objects (as many
        as an integer drawn uniformly) in view, each at a random orientation between the
        camera and a random arm body: a `CLUTTER_SPAN` fraction of the way to the camera,
        offset across the line by N(0, `CLUTTER_SPREAD`²) m; the others parked."""
        plant, context = self.scene.plant, self._context
        plant.SetPositions(context, self._full(q_arm))
        arm_bodies = np.flatnonzero(self._link_of_body > 0)
        camera = self.scene.camera_pose().translation()
        count = rng.integers(0, self.config.clutter + 1)
        shown = set(rng.choice(len(self.clutter), size=count, replace=False).tolist())
        for i, body in enumerate(self.clutter):
            if i not in shown:
                plant.SetFreeBodyPose(context, body, parked_pose(i))
                continue
            anchor = plant.get_body(BodyIndex(int(rng.choice(arm_bodies))))
            a = plant.EvalBodyPoseInWorld(context, anchor).translation()
            sight = (camera - a) / np.linalg.norm(camera - a)
            offset = rng.normal(0.0, CLUTTER_SPREAD, 3)
            offset -= offset.dot(sight) * sight
            position = a + rng.uniform(*CLUTTER_SPAN) * (camera - a) + offset
            quaternion = rng.normal(size=4)
            rotation = RotationMatrix(Quaternion(quaternion / np.linalg.norm(quaternion)))
            plant.SetFreeBodyPose(context, body, RigidTransform(rotation, position))
        return plant.GetPositions(context)

    def camera_placement(self, rng) -> RigidTransform:
        """The camera's pose for one sequence: the config's, moved by up to
        `camera_shift` m along each world axis and turned by up to `camera_turn_deg` in
        each of roll, pitch and yaw (uniform draws)."""
        c = self.config
        return moved_camera_pose(
            self.scene.default_camera,
            rng.uniform(-c.camera_shift, c.camera_shift, 3),
            rng.uniform(-c.camera_turn_deg, c.camera_turn_deg, 3),
        )

    def sequence_camera(self, index: int) -> RigidTransform:
        """The camera's pose for sequence `index`: moved (`camera_placement`) in a
        `camera_fraction` of the sequences, the config's in the others. The choice has its
        own random stream, so the placements are those of `camera_fraction` 1."""
        c = self.config
        if sequence_rng(c.seed, index, stream=4).uniform() >= c.camera_fraction:
            return self.scene.default_camera
        return self.camera_placement(sequence_rng(c.seed, index, stream=3))

    def arm_in_view(self, q_arm: np.ndarray) -> bool:
        """Whether the camera sees the arm's last two links (the lower forearm; the wrist
        with the hand) whole at q_arm (rad): neither touches the image border, and the last
        covers at least `MIN_HAND_FRACTION` of the image."""
        _, bodies, _ = self.scene.render(self._full(q_arm))
        links = self._link_of_body[bodies]
        last = self._last_link
        for link in (last - 1, last):
            seen = links == link
            if seen[0].any() or seen[-1].any() or seen[:, 0].any() or seen[:, -1].any():
                return False
        return (links == last).mean() >= MIN_HAND_FRACTION

    def sequence(self, index: int) -> dict[str, np.ndarray]:
        c = self.config
        rng = sequence_rng(c.seed, index)
        dt = 1.0 / c.fps
        if c.camera_shift or c.camera_turn_deg:
            self.scene.place_camera(self.sequence_camera(index))
        in_view = self.arm_in_view if c.motion.in_view else None
        motion = ArmMotion(c.motion, rng, self.lower, self.upper, self.ik, dt, in_view)
        n = c.frames_per_sequence
        q = np.zeros((n, 7))
        v = np.zeros((n, 7))
        u = np.zeros((n, 7))
        q[0] = motion.random_configuration()
        hold = None
        if self.clutter:
            hold = self.clutter_positions(sequence_rng(c.seed, index, stream=2), q[0])
        if self.station is not None:
            simulator, command, state = self._start_physics(q[0])
        for t in range(n):
            u[t] = motion.command(q[t])
            if t + 1 == n:
                break
            if self.station is None:
                q[t + 1] = np.clip(q[t] + dt * u[t], self.lower, self.upper)
                u[t] = (q[t + 1] - q[t]) / dt  # what the arm did: limits respected exactly
                v[t + 1] = u[t]
            else:
                command.FixValue(simulator.get_mutable_context(), u[t])
                simulator.AdvanceTo((t + 1) * dt)
                x = state.Eval(self.station.GetMyContextFromRoot(simulator.get_context()))
                q[t + 1], v[t + 1] = x[:7], x[7:]
        return self._render(q, v, u, dt, hold)

    def _start_physics(self, q0):
        scenario = self.scenario
        context = self.station.CreateDefaultContext()
        plant = self.station.GetSubsystemByName("plant")
        plant_context = plant.GetMyMutableContextFromRoot(context)
        plant.SetPositions(plant_context, self._full(q0))
        driver = self.station.GetSubsystemByName("driver")
        driver.set_commanded_positions(driver.GetMyMutableContextFromRoot(context), q0)
        command = self.station.GetInputPort(f"{self.station.robot_name}.velocity_command")
        command.FixValue(context, np.zeros(len(scenario.driver.joints)))
        simulator = Simulator(self.station, context)
        simulator.Initialize()
        return (
            simulator,
            command,
            self.station.GetOutputPort(f"{self.station.robot_name}.joint_state"),
        )

    def _render(self, q, v, u, dt, hold=None):
        frames = [self.scene.render(self._full(qt, hold)) for qt in q]
        return {
            "depth": np.array([depth_to_storage(f[0]) for f in frames]),
            "bodies": np.array([f[1] for f in frames]),
            "X_CB": np.array([f[2] for f in frames]),
            "joint_positions": q,
            "joint_velocities": v,
            "commands": u,
            "times": np.arange(len(q)) * dt,
        }
