"""Data sets for SE3-Nets and SE3-Pose-Nets: Baxter arm motions and pushed boxes, rendered
in Drake with exact ground truth (see `diagrams.data_format` and `diagrams.ground_truth`).

Physics and rendering live in separate diagrams: a renderer in the physics diagram slows
the physics even when nothing is rendered, so each frame's positions are copied into a
kinematic render diagram that draws depth and per-body labels only.

Sequences are independent: sequence i is generated from the seed sequence (seed, i), so a
data set is deterministic for its seed whatever the number of workers, and an interrupted
run resumes by generating only the missing shards.
"""

from __future__ import annotations

import copy
import dataclasses as dc
import multiprocessing
import time
import warnings
from pathlib import Path

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.common.schema import Rotation
from pydrake.geometry import Box, Sphere
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.inverse_kinematics import InverseKinematics
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import (
    AddMultibodyPlantSceneGraph,
    CoulombFriction,
    ExternallyAppliedSpatialForce,
    MultibodyPlant,
)
from pydrake.multibody.tree import BodyIndex, SpatialInertia, UnitInertia
from pydrake.solvers import Solve
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import CameraConfig
from tqdm import tqdm

from diagrams.data_format import (
    FORMAT_VERSION,
    DatasetError,
    DatasetMeta,
    SequenceEntry,
    depth_to_storage,
    read_meta,
    shard_intact,
    write_meta,
    write_shard,
)
from diagrams.ground_truth import poses_in_camera
from diagrams.scenarios import VISUAL_VARIANTS, load_scenario, with_model
from diagrams.station import (
    add_plant,
    add_rgbd_camera,
    assign_render_labels,
    body_link_labels,
    camera_info,
    camera_looking_at,
    make_station,
    moved_camera_pose,
)

DATA_SCENARIOS = ("baxter", "boxes_single", "boxes_multiple", "cartpole")
SPLIT_FRACTIONS = {"train": 0.8, "val": 0.1, "test": 0.1}
META_WRITE_S = 2.0
"""s between rewrites of meta.json while generating."""


@dc.dataclass
class ArmMotionConfig:
    """Right-arm motions of the Baxter data (thesis 3.5.1 and the authors' babbling)."""

    kind: str = "thesis"
    """'thesis': segments alternate at random between whole-arm motions to random
    reachable end-effector targets (via IK) and single-joint perturbations;
    'babbling': piecewise-constant velocities on 1..max_joints random joints."""
    speed_range: tuple[float, float] = (0.5, 1.5)  # rad/s
    hold_range: tuple[float, float] = (0.5, 1.5)  # s each segment lasts
    max_joints: int = 4
    limit_margin: float = 0.5  # rad kept clear of each joint limit
    joint_range: float | None = None
    """rad: if set, every joint also stays within this of its position in the scenario's
    `initial_positions` (a workspace in front of the camera); None: the limits alone."""
    in_view: bool = False
    """Sample the sequences' starting configurations and the whole-arm motions' targets
    where the camera sees the arm's last two links whole (thesis 3.5.1: "configurations
    sampled to be within the viewpoint of the camera"; `BaxterGenerator.arm_in_view`)."""
    joint_weights: tuple[float, ...] | None = None
    """How often each arm joint is the one a single-joint segment moves (relative weights,
    one per joint; the thesis's real data had more of the lower joints); None: all
    alike."""
    target_speed: float = 1.0  # rad/s, the fastest joint of a whole-arm motion
    target_gain: float = 3.0  # 1/s, proportional approach to the IK solution
    max_target_time: float = 3.0  # s before a whole-arm motion gives up


@dc.dataclass
class DatasetConfig:
    scenario: str = "baxter"
    """'baxter', 'boxes_single' (one box, constant size), 'boxes_multiple' (1-3 boxes) or
    'cartpole' (short sequences of the cart-pole at its 0.02 s step: fps is ignored)."""
    frames_per_sequence: int = 150
    fps: float = 30.0
    k: int = 2
    dynamics: str = "kinematic"
    """Baxter only: 'kinematic' (the arm follows the commands exactly, as the thesis's
    simulator) or 'physics' (the PD-driven station under gravity)."""
    seed: int = 0
    motion: ArmMotionConfig = dc.field(default_factory=ArmMotionConfig)
    visual_variant: str = "primitive"
    """Baxter only: the scenario's visual variant (`VISUAL_VARIANTS`) the frames are
    rendered in: 'primitive' (cylinders and boxes) or 'realistic' (robosuite's meshes)."""
    upright_fraction: float = 0.15
    """Cart-pole only: the share of sequences that start near upright (thesis: "we also
    added a few samples showing the cart being balanced")."""
    upright_forces: str = "lqr"
    """Cart-pole only, the near-upright sequences' forces: 'lqr' (balanced by an LQR on the
    true model, with noise on its force) or 'random' (the other sequences' random forces:
    the pole falls uncorrected, so a model can see the instability)."""
    upright_spread: tuple[float, float, float, float] = (0.2, 0.15, 0.2, 0.3)
    """Cart-pole only: standard deviations of the near-upright start about upright, in
    (x m, θ rad, ẋ m/s, θ̇ rad/s)."""
    clutter: int = 0
    """Baxter only: up to this many of the `CLUTTER_MODEL`'s objects in view per sequence
    (0, 1, ... as many, equally often; static, between the camera and the arm, labelled
    background), so that a model learns that objects it has not seen are not the arm."""
    camera_shift: float = 0.0
    """Baxter only, m: each sequence's camera moved by up to this along each world axis
    (uniform), so that a model sees the arm from more than one place."""
    camera_turn_deg: float = 0.0
    """Baxter only, deg: and turned about its position by up to this in each of roll,
    pitch and yaw (uniform, world axes)."""
    camera_fraction: float = 1.0
    """Baxter only: the fraction of sequences whose camera is moved and turned as above
    (drawn per sequence); the others see from the config's camera, so that a model keeps
    the nominal view's precision."""

    def validate(self) -> None:
        if self.scenario not in DATA_SCENARIOS:
            raise DatasetError(f"scenario must be one of {DATA_SCENARIOS}, not {self.scenario!r}")
        if self.dynamics not in ("kinematic", "physics"):
            raise DatasetError(f"dynamics must be kinematic or physics, not {self.dynamics!r}")
        if self.motion.kind not in ("thesis", "babbling"):
            raise DatasetError(f"motion kind must be thesis or babbling, not {self.motion.kind!r}")
        if self.visual_variant not in VISUAL_VARIANTS:
            raise DatasetError(
                f"visual_variant must be one of {VISUAL_VARIANTS}, not {self.visual_variant!r}"
            )
        if self.visual_variant != "primitive" and self.scenario != "baxter":
            raise DatasetError(
                f"visual_variant applies to the baxter scenario, not {self.scenario}"
            )
        if self.motion.joint_range is not None and not self.motion.joint_range > 0:
            raise DatasetError(f"joint_range must be positive, not {self.motion.joint_range}")
        weights = self.motion.joint_weights
        if weights is not None and self.motion.kind != "thesis":
            raise DatasetError("joint_weights apply to the thesis's motions (single joints)")
        if weights is not None and (
            len(weights) != 7
            or not all(np.isfinite(w) and w >= 0 for w in weights)
            or sum(weights) <= 0
        ):
            raise DatasetError(
                f"joint_weights must be 7 finite weights >= 0, not all 0, not {weights}"
            )
        if not 1 <= self.k < self.frames_per_sequence:
            raise DatasetError("k must be at least 1 and below frames_per_sequence")
        if not 0.0 <= self.upright_fraction <= 1.0:
            raise DatasetError(f"upright_fraction must be in [0, 1], not {self.upright_fraction}")
        if self.upright_forces not in ("lqr", "random"):
            raise DatasetError(f"upright_forces must be lqr or random, not {self.upright_forces!r}")
        if not 0 <= self.clutter <= len(CLUTTER_OBJECTS):
            raise DatasetError(
                f"clutter must be in [0, {len(CLUTTER_OBJECTS)}], not {self.clutter}"
            )
        if self.clutter and self.scenario != "baxter":
            raise DatasetError(f"clutter applies to the baxter scenario, not {self.scenario}")
        if not (self.camera_shift >= 0 and 0 <= self.camera_turn_deg <= 45):
            raise DatasetError(
                f"camera_shift must be >= 0 m and camera_turn_deg in [0, 45], not "
                f"{self.camera_shift} and {self.camera_turn_deg}"
            )
        if not 0 <= self.camera_fraction <= 1:
            raise DatasetError(f"camera_fraction must be in [0, 1], not {self.camera_fraction}")
        if (self.camera_shift or self.camera_turn_deg) and self.scenario != "baxter":
            raise DatasetError(
                f"camera_shift and camera_turn_deg apply to the baxter scenario, not "
                f"{self.scenario}"
            )
        if len(self.upright_spread) != 4 or min(self.upright_spread) < 0:
            raise DatasetError(
                f"upright_spread must be 4 non-negative values (x, θ, ẋ, θ̇), not "
                f"{self.upright_spread}"
            )


def sequence_rng(seed: int, index: int, stream: int = 0) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([seed, index, stream]))


def split_of(seed: int, index: int) -> str:
    """train / val / test of a sequence, stable whatever the number of sequences."""
    u = sequence_rng(seed, index, stream=1).uniform()
    return "train" if u < SPLIT_FRACTIONS["train"] else "val" if u < 0.9 else "test"


# --------------------------------------------------------------------------- rendering


class RenderScene:
    """A kinematic diagram (plant, scene graph, one camera) that renders depth and
    per-body labels for given plant positions."""

    def __init__(
        self, builder: DiagramBuilder, plant: MultibodyPlant, scene_graph, camera: CameraConfig
    ):
        assign_render_labels(plant, scene_graph, np.arange(plant.num_bodies()))
        config = copy.copy(camera)
        config.rgb = False
        self._sensor = add_rgbd_camera(builder, plant, scene_graph, "camera", config)
        self.info = camera_info(config)
        self.plant = plant
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self.default_camera = RigidTransform(  # a copy: GetX_PB refers into the context
            self._sensor.GetX_PB(self._sensor.GetMyContextFromRoot(self.context))
        )
        """X_PC, the camera's pose in its parent frame as the config places it."""
        self._plant_context = plant.GetMyMutableContextFromRoot(self.context)
        self._depth = self.diagram.GetOutputPort("camera.depth_image")
        self._bodies = self.diagram.GetOutputPort("camera.label_image")
        self._X_WC = self.diagram.GetOutputPort("camera.X_WC")
        self._poses = plant.get_body_poses_output_port()

    def camera_pose(self) -> RigidTransform:
        """X_WC, the camera's pose in the world."""
        return self._X_WC.Eval(self.context)

    def place_camera(self, X_PC: RigidTransform) -> None:
        """Puts the camera at X_PC in its parent frame, for the renders that follow."""
        self._sensor.SetX_PB(self._sensor.GetMyMutableContextFromRoot(self.context), X_PC)

    def render(self, positions: np.ndarray):
        """(depth (H, W) float32 m, bodies (H, W) uint8, X_CB (B, 4, 4))."""
        self.plant.SetPositions(self._plant_context, positions)
        depth = np.array(self._depth.Eval(self.context).data[..., 0])
        bodies = np.array(self._bodies.Eval(self.context).data[..., 0]).astype(np.uint8)
        X_CB = poses_in_camera(self._X_WC.Eval(self.context), self._poses.Eval(self._plant_context))
        return depth, bodies, X_CB


def _body_names(plant: MultibodyPlant) -> list[str]:
    return [
        plant.get_body(BodyIndex(i)).scoped_name().get_full() for i in range(plant.num_bodies())
    ]


# --------------------------------------------------------------------------- Baxter


CLUTTER_MODEL = "package://structdyn/objects/clutter.sdf"
CLUTTER_OBJECTS = ("cube", "bar", "slab", "post", "can", "ball")
"""The clutter model's bodies (free, visual only)."""
CLUTTER_SPAN = (0.1, 0.7)
"""Where a clutter object goes on the way from an arm body to the camera (fractions)."""
CLUTTER_SPREAD = 0.08
"""m, standard deviation of a clutter object's offset across that line of sight."""
CLUTTER_PARKED = (0.0, 0.0, -20.0)
"""m, world: where unused clutter waits, below the floor and out of view."""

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
            plant.SetFreeBodyPose(self._context, body, _parked(i))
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
        names = _body_names(plant)
        return _meta(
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
                plant.SetFreeBodyPose(context, body, _parked(i))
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


def _parked(i: int) -> RigidTransform:
    return RigidTransform(np.array(CLUTTER_PARKED) + [0.5 * i, 0.0, 0.0])


# --------------------------------------------------------------------------- boxes

BOX_BODIES = ("ball", "box0", "box1", "box2")
BALL_RADIUS = 0.04  # m
BALL_MASS = 0.3  # kg
BOX_DENSITY = 150.0  # kg/m³
BOX_CAMERA = dict(width=320, height=240, fx=294.68, fy=294.68, cx=160.25, cy=120.25)


@dc.dataclass
class BoxSceneParams:
    """One pushed-box scene (thesis 2.3.1): a ball pushed by a constant force into a box."""

    table_size: tuple[float, float]
    box_sizes: list[tuple[float, float, float]]
    box_poses: list[tuple[float, float, float]]  # x, y, yaw on the table
    ball_xy: tuple[float, float]
    force: tuple[float, float, float]  # N, world frame, on the ball
    target: int


def sample_box_scene(rng, multiple: bool) -> BoxSceneParams:
    table = (rng.uniform(0.8, 1.2), rng.uniform(0.6, 1.0))
    count = rng.integers(1, 4) if multiple else 1
    sizes, poses = [], []
    for _ in range(count):
        size = tuple(rng.uniform(0.06, 0.16, 3)) if multiple else (0.1, 0.1, 0.1)
        for _attempt in range(50):
            xy = rng.uniform([-0.25, -0.25], [0.25, 0.25])
            if all(np.hypot(*(xy - np.array(p[:2]))) > 0.2 for p in poses):
                break
        sizes.append(size)
        poses.append((xy[0], xy[1], rng.uniform(-np.pi, np.pi)))
    target = int(rng.integers(count))
    direction = rng.uniform(-np.pi, np.pi)
    distance = rng.uniform(0.15, 0.3)
    box_xy = np.array(poses[target][:2])
    ball_xy = box_xy + distance * np.array([np.cos(direction), np.sin(direction)])
    push = box_xy - ball_xy + rng.normal(0, 0.02, 2)
    push = push / np.linalg.norm(push) * rng.uniform(3.0, 8.0)
    return BoxSceneParams(table, sizes, poses, tuple(ball_xy), (push[0], push[1], 0.0), target)


def _add_box_scene(plant: MultibodyPlant, params: BoxSceneParams) -> None:
    """Table (top at z = 0, welded), the ball and box0..box2 (unused boxes are parked far
    from the table, out of the camera's view) as free bodies."""
    friction = CoulombFriction(0.4, 0.3)
    tx, ty = params.table_size
    table_shape = Box(tx, ty, 0.05)
    X_table = RigidTransform([0, 0, -0.025])
    plant.RegisterVisualGeometry(
        plant.world_body(), X_table, table_shape, "table", [0.5, 0.35, 0.2, 1]
    )
    plant.RegisterCollisionGeometry(plant.world_body(), X_table, table_shape, "table", friction)
    colours = [[0.9, 0.1, 0.1, 1], [0.1, 0.3, 0.9, 1], [0.1, 0.7, 0.2, 1], [0.9, 0.8, 0.1, 1]]
    for i, name in enumerate(BOX_BODIES):
        if name == "ball":
            shape, mass = Sphere(BALL_RADIUS), BALL_MASS
            inertia = UnitInertia.SolidSphere(BALL_RADIUS)
        else:
            size = params.box_sizes[i - 1] if i - 1 < len(params.box_sizes) else (0.05, 0.05, 0.05)
            shape, mass = Box(*size), BOX_DENSITY * float(np.prod(size))
            inertia = UnitInertia.SolidBox(*size)
        body = plant.AddRigidBody(name, SpatialInertia(mass, np.zeros(3), inertia))
        plant.RegisterVisualGeometry(body, RigidTransform(), shape, name, colours[i])
        plant.RegisterCollisionGeometry(body, RigidTransform(), shape, name, friction)
    plant.Finalize()


def _box_positions(plant: MultibodyPlant, params: BoxSceneParams) -> np.ndarray:
    context = plant.CreateDefaultContext()
    bx, by = params.ball_xy
    plant.SetFreeBodyPose(
        context, plant.GetBodyByName("ball"), RigidTransform([bx, by, BALL_RADIUS])
    )
    for i in range(3):
        body = plant.GetBodyByName(f"box{i}")
        if i < len(params.box_sizes):
            x, y, yaw = params.box_poses[i]
            X = RigidTransform(RollPitchYaw(0, 0, yaw), [x, y, params.box_sizes[i][2] / 2])
        else:
            X = RigidTransform([20.0 + 2 * i, 0, 0.025])  # parked, out of view
        plant.SetFreeBodyPose(context, body, X)
    return plant.GetPositions(context)


def box_camera_config() -> CameraConfig:
    """The thesis's intrinsics, looking at the table centre from the front and above."""
    c = BOX_CAMERA
    config = CameraConfig(width=c["width"], height=c["height"], center_x=c["cx"], center_y=c["cy"])
    config.focal = CameraConfig.FocalLength(x=c["fx"], y=c["fy"])
    config.label, config.depth, config.rgb = True, True, False
    config.z_far = 5.0
    X_WC = camera_looking_at([0.55, 0.0, 0.5], np.zeros(3))
    config.X_PB.base_frame = "world"
    config.X_PB.translation = X_WC.translation()
    config.X_PB.rotation = Rotation(X_WC.rotation())
    return config


class BoxGenerator:
    """Generates pushed-box sequences (one plant per scene: sizes vary)."""

    def __init__(self, config: DatasetConfig):
        self.config = config
        self.multiple = config.scenario == "boxes_multiple"

    def meta(self) -> DatasetMeta:
        params = sample_box_scene(np.random.default_rng(0), self.multiple)
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
        _add_box_scene(plant, params)
        labels = np.zeros(plant.num_bodies(), int)
        for k, name in enumerate(BOX_BODIES, start=1):
            labels[plant.GetBodyByName(name).index()] = k
        info = camera_info(box_camera_config())
        controls = [
            "ball_x",
            "ball_y",
            "ball_z",
            "ball_qw",
            "ball_qx",
            "ball_qy",
            "ball_qz",
            "force_x",
            "force_y",
            "force_z",
        ]
        return _meta(
            self.config, self.config.scenario, info, [], controls, _body_names(plant), labels
        )

    def sequence(self, index: int) -> dict[str, np.ndarray]:
        c = self.config
        rng = sequence_rng(c.seed, index)
        params = sample_box_scene(rng, self.multiple)
        # physics, no renderer
        builder = DiagramBuilder()
        plant, _ = AddMultibodyPlantSceneGraph(builder, 1e-3)
        _add_box_scene(plant, params)
        diagram = builder.Build()
        context = diagram.CreateDefaultContext()
        plant_context = plant.GetMyMutableContextFromRoot(context)
        plant.SetPositions(plant_context, _box_positions(plant, params))
        force = ExternallyAppliedSpatialForce()
        force.body_index = plant.GetBodyByName("ball").index()
        force.F_Bq_W = SpatialForce(np.zeros(3), np.array(params.force))
        plant.get_applied_spatial_force_input_port().FixValue(plant_context, [force])
        simulator = Simulator(diagram, context)
        simulator.Initialize()
        # rendering, no physics
        render_builder = DiagramBuilder()
        render_plant, render_graph = AddMultibodyPlantSceneGraph(render_builder, 0.0)
        _add_box_scene(render_plant, params)
        scene = RenderScene(render_builder, render_plant, render_graph, box_camera_config())
        dt = 1.0 / c.fps
        arrays = {name: [] for name in ("depth", "bodies", "X_CB", "commands", "times")}
        ball = plant.GetBodyByName("ball")
        active = [ball] + [plant.GetBodyByName(f"box{i}") for i in range(len(params.box_sizes))]
        for t in range(c.frames_per_sequence):
            simulator.AdvanceTo(t * dt)
            heights = [plant.EvalBodyPoseInWorld(plant_context, b).translation()[2] for b in active]
            if min(heights) < -0.02:
                break  # an object left the table: the thesis discards these frames
            depth, bodies, X_CB = scene.render(plant.GetPositions(plant_context))
            X_CW = X_CB[0]  # the world body's pose in the camera frame
            X_C_ball = X_CB[int(ball.index())]
            quaternion = RotationMatrix(X_C_ball[:3, :3]).ToQuaternion()
            force_C = X_CW[:3, :3] @ np.array(params.force)
            arrays["commands"].append(np.concatenate([X_C_ball[:3, 3], quaternion.wxyz(), force_C]))
            arrays["depth"].append(depth_to_storage(depth))
            arrays["bodies"].append(bodies)
            arrays["X_CB"].append(X_CB)
            arrays["times"].append(t * dt)
        n = len(arrays["times"])
        result = {name: np.array(values) for name, values in arrays.items()}
        result["joint_positions"] = np.zeros((n, 0))
        result["joint_velocities"] = np.zeros((n, 0))
        return result


# --------------------------------------------------------------------------- data sets


# --------------------------------------------------------------------------- cart-pole


class CartPoleGenerator:
    """Cart-pole sequences (thesis 3.7.2): a random initial state (cart x in +-0.6 m, any
    pole angle, x' in +-1 m/s, pole rate in +-4 rad/s) and random forces, uniform in
    +-MAX_FORCE, each held 1-5 steps; or, for `upright_fraction` of them, a state near
    upright (normal about it, `upright_spread`), balanced by an LQR on the true model with
    noise on its force (`upright_forces='lqr'`) or left to fall under the random forces
    ('random'). The control of frame n is the force applied from frame n to n + 1 (N)."""

    def __init__(self, config: DatasetConfig):
        from diagrams.cartpole import MAX_FORCE, make_cartpole_station, upright_state

        self.config = config
        self.max_force = MAX_FORCE
        self.upright = upright_state()
        scenario = load_scenario("cartpole")
        self.scenario = scenario
        builder = DiagramBuilder()
        plant, scene_graph = add_plant(builder, scenario)
        self.scene = RenderScene(builder, plant, scene_graph, scenario.cameras["camera0"])
        self.station = make_cartpole_station(scenario, cameras=False)
        self.context = self.station.CreateDefaultContext()
        self.plant = self.station.GetSubsystemByName("plant")
        self.plant_context = self.plant.GetMyMutableContextFromRoot(self.context)
        self.force = self.station.GetInputPort("force")
        self.force.FixValue(self.context, [0.0])
        self.lqr_gain = _upright_lqr_gain(scenario, self.upright)
        self.simulator = Simulator(self.station, self.context)

    def meta(self) -> DatasetMeta:
        plant = self.scene.plant
        labels = body_link_labels(plant, self.scenario.labelled_joints)
        return _meta(
            self.config, "cartpole", self.scene.info, ["CartSlider", "PolePin"], ["force"],
            _body_names(plant), labels,
        )  # fmt: skip

    def sequence(self, index: int) -> dict[str, np.ndarray]:
        from diagrams.cartpole import DT, angle_from_upright

        rng = sequence_rng(self.config.seed, index)
        n = self.config.frames_per_sequence
        upright = rng.uniform() < self.config.upright_fraction
        balancing = upright and self.config.upright_forces == "lqr"
        if upright:
            x0 = self.upright + rng.normal(0, self.config.upright_spread)
        else:
            x0 = rng.uniform([-0.6, -np.pi, -1.0, -4.0], [0.6, np.pi, 1.0, 4.0])
        self.context.SetTime(0.0)
        self.plant.SetPositionsAndVelocities(self.plant_context, x0)
        self.simulator.Initialize()
        states, forces = [x0], []
        force, hold = 0.0, 0
        for t in range(n):
            x = states[-1]
            if balancing:
                error = x - self.upright
                error[1] = angle_from_upright(x[1])
                force = float(-(self.lqr_gain @ error)[0] + rng.normal(0, 0.1 * self.max_force))
            elif hold == 0:
                force, hold = rng.uniform(-self.max_force, self.max_force), int(rng.integers(1, 6))
            hold = max(hold - 1, 0)
            force = float(np.clip(force, -self.max_force, self.max_force))
            forces.append([force])
            if t + 1 == n:
                break
            self.force.FixValue(self.context, [force])
            self.simulator.AdvanceTo((t + 1) * DT)
            states.append(self.plant.GetPositionsAndVelocities(self.plant_context).copy())
        states = np.array(states)
        frames = [self.scene.render(x[:2]) for x in states]  # positions: cart x, pole angle
        return {
            "depth": np.array([depth_to_storage(f[0]) for f in frames]),
            "bodies": np.array([f[1] for f in frames]),
            "X_CB": np.array([f[2] for f in frames]),
            "joint_positions": states[:, :2],
            "joint_velocities": states[:, 2:],
            "commands": np.array(forces),
            "times": np.arange(n) * DT,
        }


def _upright_lqr_gain(scenario, upright: np.ndarray) -> np.ndarray:
    """K (1, 4) of u = -K (x - x_up), from continuous-time LQR on the cart-pole linearised
    at upright (a continuous copy of the plant: the discrete one has abstract state)."""
    from pydrake.multibody.parsing import ModelDirectives, ProcessModelDirectives
    from pydrake.multibody.plant import MultibodyPlant as Plant
    from pydrake.systems.controllers import LinearQuadraticRegulator

    from diagrams.model_assets import make_parser

    plant = Plant(0.0)
    directives = ModelDirectives(directives=scenario.directives)
    ProcessModelDirectives(directives, plant, make_parser(plant))
    plant.Finalize()
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, upright)
    plant.get_actuation_input_port().FixValue(context, [0.0])
    regulator = LinearQuadraticRegulator(
        plant, context, np.diag([10.0, 100.0, 1.0, 1.0]), np.eye(1) * 0.01,
        input_port_index=plant.get_actuation_input_port().get_index(),
    )  # fmt: skip
    return -regulator.D()


def _meta(config, kind, info, joints, controls, bodies, labels) -> DatasetMeta:
    labels = [int(x) for x in labels]
    return DatasetMeta(
        format_version=FORMAT_VERSION,
        kind=kind,
        generator=dc.asdict(config),
        seed=config.seed,
        fps=config.fps,
        k=config.k,
        width=info.width(),
        height=info.height(),
        intrinsics=dict(
            fx=info.focal_x(), fy=info.focal_y(), cx=info.center_x(), cy=info.center_y()
        ),
        joint_names=joints,
        control_names=controls,
        body_names=bodies,
        body_labels=labels,
        label_names={
            str(k): [b for b, label in zip(bodies, labels, strict=True) if label == k]
            for k in range(max(labels) + 1)
        },
    )


def make_generator(config: DatasetConfig):
    config.validate()
    if config.scenario == "cartpole":
        return CartPoleGenerator(config)
    return BaxterGenerator(config) if config.scenario == "baxter" else BoxGenerator(config)


_WORKER = None


def _worker_init(config: DatasetConfig) -> None:
    global _WORKER
    _WORKER = make_generator(config)


def _worker_sequence(job: tuple[int, str]) -> tuple[int, int, str]:
    index, path = job
    arrays = _WORKER.sequence(index)
    digest = write_shard(Path(path), arrays)
    return index, len(arrays["times"]), digest


def generate_dataset(
    config: DatasetConfig, out: str | Path, frames: int, workers: int = 1, progress: bool = True
) -> DatasetMeta:
    """Generates (or resumes, or extends) a data set of at least `frames` frames in `out`.

    Sequences 0, 1, 2, ... are added in batches until the frames suffice (object scenes
    end early when an object leaves the table, so their count is not known in advance).
    An existing meta.json must have the same settings, else DatasetError; its shards are
    kept and only missing ones are generated, in `workers` processes."""
    config.validate()
    out = Path(out)
    (out / "shards").mkdir(parents=True, exist_ok=True)
    generator = make_generator(config)
    meta = generator.meta()
    if (out / "meta.json").exists():
        existing = read_meta(out)
        defaults = dc.asdict(DatasetConfig())  # for fields added after a set was written
        existing.generator = {
            k: defaults[k] for k in meta.generator if k not in existing.generator
        } | existing.generator
        for key, value in defaults.items():  # and nested ones (motion.joint_range)
            if isinstance(value, dict) and isinstance(existing.generator.get(key), dict):
                existing.generator[key] = value | existing.generator[key]
        if existing.settings() != meta.settings():
            changed = sorted(
                k for k in meta.settings() if meta.settings()[k] != existing.settings().get(k)
            )
            raise DatasetError(
                f"{out}/meta.json was written with other settings ({', '.join(changed)}); "
                "use another output folder"
            )
        meta.sequences = [s for s in existing.sequences if shard_intact(out / s.file, s)]
        lost = len(existing.sequences) - len(meta.sequences)
        if lost:
            warnings.warn(
                f"{out}: {lost} shard(s) missing or damaged; generating them again",
                stacklevel=2,
            )
    write_meta(out, meta)
    bar = tqdm(
        total=frames,
        initial=min(meta.num_frames, frames),
        unit="frame",
        disable=not progress,
        desc=f"generating {config.scenario}",
    )

    last_write = time.monotonic()

    def save_meta():
        meta.sequences.sort(key=lambda s: s.index)
        write_meta(out, meta)

    def record(index, n, digest):
        """Adds a written shard; meta.json is rewritten at most every META_WRITE_S (each
        rewrite is O(sequences): rewriting it per shard made 25K sequences 5x slower), so
        a run cut short regenerates the shards of its last seconds."""
        nonlocal last_write
        file = f"shards/seq_{index:05d}.npz"
        meta.sequences.append(SequenceEntry(index, file, n, split_of(config.seed, index), digest))
        if time.monotonic() - last_write > META_WRITE_S:
            save_meta()
            last_write = time.monotonic()
        bar.update(min(n, max(frames - bar.n, 0)))

    pool = None
    try:
        while meta.num_frames < frames:
            done = {s.index for s in meta.sequences}
            mean = meta.num_frames / len(done) if done else config.frames_per_sequence
            wanted = len(done) + int(np.ceil((frames - meta.num_frames) / max(mean, 1.0)))
            jobs = [
                (i, str(out / "shards" / f"seq_{i:05d}.npz"))
                for i in range(wanted)
                if i not in done
            ]
            if workers <= 1:
                for index, path in jobs:
                    arrays = generator.sequence(index)
                    record(index, len(arrays["times"]), write_shard(Path(path), arrays))
                continue
            if pool is None:
                context = multiprocessing.get_context("spawn")
                pool = context.Pool(workers, initializer=_worker_init, initargs=(config,))
            for result in pool.imap_unordered(_worker_sequence, jobs):
                record(*result)
    finally:
        if pool is not None:
            pool.close()
            pool.join()
        save_meta()
        bar.close()
    return meta
