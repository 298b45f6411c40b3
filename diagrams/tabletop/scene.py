"""The Sawyer tabletop of Imagined Value Gradients (thesis 4.5.1) as two Drake diagrams.

* The physics diagram (`diagrams.tabletop.env.make_tabletop_diagram`): the
  `sawyer_tabletop` scenario's station at a 10 ms step without cameras, the joint-velocity
  driver of the arm and both fingers, the 5-D end-effector action turned into joint
  velocities by differential IK (`EndEffectorVelocityCommand`), a `GraspSensor`, the
  task's reward and proprioception systems and, optionally, Meshcat. It has no renderer:
  a renderer in the physics diagram slows every step (PITFALLS.md), so images come from
* the render diagram (`TabletopRenderer`): the same models, kinematic only, with the two
  64x64 colour cameras; it copies the physics plant's positions once per control step.

Frames: world z up, table top at z = 0.75 m; the tool centre point (TCP) is the gripper
model's `tcp` frame, between the fingertip pads; its z axis points out of the gripper,
i.e. down (-z of the world) when the gripper points at the table.
"""

from __future__ import annotations

import copy
import dataclasses as dc
import os

import numpy as np
import trimesh
from pydrake.common import MemoryFile
from pydrake.common.schema import Transform
from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    Box,
    Cylinder,
    GeometryInstance,
    InMemoryMesh,
    Mesh,
    PerceptionProperties,
    Rgba,
    Role,
    Sphere,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.inverse_kinematics import (
    DifferentialInverseKinematicsParameters,
    DifferentialInverseKinematicsStatus,
    DoDifferentialInverseKinematics,
    InverseKinematics,
)
from pydrake.multibody.parsing import AddModel, ModelDirective
from pydrake.multibody.plant import ContactResults, MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.solvers import Solve
from pydrake.systems.framework import DiagramBuilder, LeafSystem

from diagrams.sim.scenarios import Scenario, load_scenario
from diagrams.sim.station import add_plant, add_rgbd_camera

ARM_JOINTS = [f"right_j{i}" for i in range(7)]
FINGER_JOINTS = ["left_finger_joint", "right_finger_joint"]
TCP_FRAME = ("gripper", "tcp")
FINGER_BODIES = ("left_finger", "right_finger")
TABLE_HEIGHT = 0.75
"""z of the table top in world (m)."""
OBJECT_FILES = {
    "red_cube": "package://structdyn/objects/red_cube.sdf",
    "blue_cube": "package://structdyn/objects/blue_cube.sdf",
    "yellow_cube": "package://structdyn/objects/yellow_cube.sdf",
    "yellow_ball": "package://structdyn/objects/yellow_ball.sdf",
}
OBJECT_HALF_HEIGHTS = {
    "red_cube": 0.025,
    "blue_cube": 0.025,
    "yellow_cube": 0.03,
    "yellow_ball": 0.02,
}
COLOUR_TWIN = "red_cube_as_blue"
"""Render-only blue twin of the red cube, for the colour-switching task."""


@dc.dataclass
class TabletopConfig:
    """Physical and control settings of the tabletop (SI units; thesis 4.5.1 where given)."""

    scenario: str = "sawyer_tabletop"
    time_step: float = 0.01
    """Simulation step (s)."""
    control_period: float = 0.05
    """One action is held for this long (s): 5 simulation steps."""
    episode_steps: int = 200
    """Control steps per episode (10 s)."""
    max_tcp_speed: float = 0.3
    """TCP speed (m/s) of a translation action of 1 along one axis."""
    max_wrist_rate: float = 1.5
    """Wrist yaw rate (rad/s) of a rotation action of 1."""
    max_finger_speed: float = 0.1
    """Finger speed (m/s, each finger) of a gripper action of 1; +1 closes."""
    orientation_gain: float = 5.0
    """Gain (1/s) that keeps the gripper pointing down against roll/pitch drift."""
    workspace_lower: list[float] = dc.field(default_factory=lambda: [0.40, -0.40, 0.765])
    workspace_upper: list[float] = dc.field(default_factory=lambda: [0.95, 0.40, 1.15])
    """Box (world, m) the TCP is kept in; an action pushing out of it is cut to zero."""
    work_area_center: list[float] = dc.field(default_factory=lambda: [0.65, 0.0])
    work_area_size: list[float] = dc.field(default_factory=lambda: [0.30, 0.60])
    """Table area (x, y extent, m) objects are spawned on: 30 x 60 cm."""
    hand_height: list[float] = dc.field(default_factory=lambda: [0.10, 0.20])
    """Range of the initial TCP height above the table (m)."""
    object_separation: float = 0.09
    """Minimum distance between spawned objects' centres (m)."""
    image_size: int = 64
    """Width = height of each camera image (pixels)."""
    max_object_speed: float = 10.0
    """An object faster than this (m/s) marks the simulation as unstable."""


def tabletop_scenario(config: TabletopConfig, objects: list[str]) -> Scenario:
    """The scenario of `config.scenario` at the tabletop's time step, with the arm and both
    fingers driven, colour-only cameras of `config.image_size`, and exactly `objects` on the
    table (the scenario's own red and blue cube directives are replaced)."""
    scenario = copy.deepcopy(load_scenario(config.scenario))
    scenario.plant_config.time_step = config.time_step
    scenario.driver.joints = ARM_JOINTS + FINGER_JOINTS
    scenario.driver.control_period = config.time_step
    unknown = [name for name in objects if name not in OBJECT_FILES]
    if unknown:
        raise ValueError(f"unknown objects {unknown}; known: {sorted(OBJECT_FILES)}")
    scenario.directives = [
        d
        for d in scenario.directives
        if d.add_model is None or d.add_model.name not in OBJECT_FILES
    ]
    for index, name in enumerate(objects):
        scenario.directives.append(_object_directive(name, OBJECT_FILES[name], index))
    for camera in scenario.cameras.values():
        camera.width = camera.height = config.image_size
        camera.depth = camera.label = False
    return scenario


def _object_directive(name: str, file: str, index: int, body: str = "") -> ModelDirective:
    """Adds a free object (model `name`, its one body `body`, by default also `name`),
    parked on its own spot above the table until a reset places it."""
    pose = Transform(RigidTransform([0.65, -0.3 + 0.15 * index, TABLE_HEIGHT + 0.1]))
    return ModelDirective(
        add_model=AddModel(name=name, file=file, default_free_body_pose={body or name: pose})
    )


def tcp_frame(plant: MultibodyPlant):
    return plant.GetFrameByName(TCP_FRAME[1], plant.GetModelInstanceByName(TCP_FRAME[0]))


def gripper_down(yaw: float) -> RotationMatrix:
    """R_WT of a gripper pointing down (TCP z = world -z) turned by `yaw` (rad) about
    world z; at yaw 0 the fingers open along world y."""
    return RotationMatrix.MakeZRotation(yaw) @ RotationMatrix.MakeXRotation(np.pi)


def tcp_yaw(R_WT: RotationMatrix) -> float:
    """The yaw (rad) of a down-pointing gripper: the inverse of `gripper_down`, read from
    where the TCP's y axis points (gripper_down(yaw) has y = (sin yaw, -cos yaw, 0))."""
    y_axis = R_WT.matrix()[:, 1]
    return float(np.arctan2(y_axis[0], -y_axis[1]))


class EndEffectorVelocityCommand(LeafSystem):
    """The 5-D action -> joint velocities of the arm and fingers, by differential IK.

    action (5, each in [-1, 1]): TCP translation velocity along world x, y, z (times
    `max_tcp_speed`), gripper (+1 closes; times `max_finger_speed`), wrist yaw rate about
    world z (times `max_wrist_rate`). Roll and pitch are servoed to keep the gripper
    pointing down. A translation that would leave the workspace box is cut to zero on
    that axis. Once per control period the action is sampled and the IK solved at the
    driver's commanded configuration (so the command integrates consistently); its QP
    respects the arm's joint position and velocity limits over that period. A non-finite
    action entry counts as 0 (the environment rejects such actions before they get here).

    Ports: input action (5), commanded_position (9: arm, fingers); output
    velocity_command (9), for the JointVelocityDriver, held for one control period.
    `offset` (s) delays the sampling within the period (after a controller's update).
    """

    def __init__(self, plant: MultibodyPlant, config: TabletopConfig, offset: float = 0.0):
        super().__init__()
        self._plant = plant
        self._context = plant.CreateDefaultContext()
        self._tcp = tcp_frame(plant)
        self._config = config
        joints = [plant.GetJointByName(name) for name in ARM_JOINTS]
        self._q_rows = np.array([j.position_start() for j in joints])
        self._v_cols = np.array([j.velocity_start() for j in joints])
        self._params = DifferentialInverseKinematicsParameters(7, 7)
        self._params.set_time_step(config.control_period)
        self._params.set_joint_position_limits(_limits(joints, "position"))
        self._params.set_joint_velocity_limits(_limits(joints, "velocity"))
        self._lower = np.array(config.workspace_lower)
        self._upper = np.array(config.workspace_upper)
        self._action = self.DeclareVectorInputPort("action", 5)
        self._commanded = self.DeclareVectorInputPort("commanded_position", 9)
        self._velocity = self.DeclareDiscreteState(9)
        self.DeclarePeriodicDiscreteUpdateEvent(config.control_period, offset, self._update)
        self.DeclareStateOutputPort("velocity_command", self._velocity)

    def _update(self, context, discrete_state):
        action = np.zeros(5)
        if self._action.HasValue(context):
            action = np.clip(np.nan_to_num(self._action.Eval(context)), -1.0, 1.0)
        commanded = self._commanded.Eval(context)
        arm = self.arm_velocities(commanded[:7], action)
        finger = -action[3] * self._config.max_finger_speed
        discrete_state.set_value(self._velocity, np.concatenate([arm, [finger, finger]]))

    def arm_velocities(self, q_arm: np.ndarray, action: np.ndarray) -> np.ndarray:
        """Arm joint velocities (rad/s) that move the TCP as `action` asks, from q_arm."""
        positions = self._plant.GetPositions(self._context)
        positions[self._q_rows] = q_arm
        self._plant.SetPositions(self._context, positions)
        X_WT = self._tcp.CalcPoseInWorld(self._context)
        velocity = action[:3] * self._config.max_tcp_speed
        p = X_WT.translation()
        velocity[(p <= self._lower) & (velocity < 0)] = 0.0
        velocity[(p >= self._upper) & (velocity > 0)] = 0.0
        R_WT = X_WT.rotation()
        error = (gripper_down(tcp_yaw(R_WT)) @ R_WT.inverse()).ToAngleAxis()
        omega = self._config.orientation_gain * error.angle() * error.axis()
        omega[2] = action[4] * self._config.max_wrist_rate
        world = self._plant.world_frame()
        J = self._plant.CalcJacobianSpatialVelocity(
            self._context, JacobianWrtVariable.kV, self._tcp, np.zeros(3), world, world
        )[:, self._v_cols]
        result = DoDifferentialInverseKinematics(
            q_arm, np.zeros(7), np.concatenate([omega, velocity]), J, self._params
        )
        if result.status != DifferentialInverseKinematicsStatus.kSolutionFound:
            return np.zeros(7)
        return np.asarray(result.joint_velocities)


def _limits(joints, kind: str) -> tuple[np.ndarray, np.ndarray]:
    if kind == "position":
        return (
            np.array([j.position_lower_limits()[0] for j in joints]),
            np.array([j.position_upper_limits()[0] for j in joints]),
        )
    speed = np.array([j.velocity_upper_limits()[0] for j in joints])
    return -speed, speed


def solve_tcp_pose(
    plant: MultibodyPlant, context, X_WT: RigidTransform, tolerance: float = 1e-3
) -> np.ndarray | None:
    """Arm joint positions (rad, ARM_JOINTS order) that put the TCP at X_WT, within
    `tolerance` (m, and rad of orientation), starting from the positions in `context`
    (which are left unchanged); None if the IK fails."""
    ik = InverseKinematics(plant, context)
    tcp, world = tcp_frame(plant), plant.world_frame()
    p = X_WT.translation()
    ik.AddPositionConstraint(tcp, np.zeros(3), world, p - tolerance, p + tolerance)
    ik.AddOrientationConstraint(world, X_WT.rotation(), tcp, RotationMatrix(), tolerance)
    guess = plant.GetPositions(context)
    # Everything but the arm stays where it is (free objects' quaternions included: left
    # free, some object yaws kept the solver from converging).
    arm = [plant.GetJointByName(name).position_start() for name in ARM_JOINTS]
    others = np.setdiff1d(np.arange(len(guess)), arm)
    ik.prog().AddBoundingBoxConstraint(guess[others], guess[others], ik.q()[others])
    ik.prog().AddQuadraticErrorCost(np.eye(len(guess)) * 1e-3, guess, ik.q())
    result = Solve(ik.prog(), guess)
    plant.SetPositions(context, guess)  # the IK evaluates its constraints in `context`
    if not result.is_success():
        return None
    return result.GetSolution(ik.q())[arm]


class GraspSensor(LeafSystem):
    """Whether both fingertip pads touch the same object (thesis: the gripper's "inward
    grasp signal"), from the plant's contact results (hydroelastic and point contacts).

    Ports: input contact_results (ContactResults); outputs grasp (1: 1.0 or 0.0) and
    grasped_body (1: BodyIndex of the grasped object, -1 if none)."""

    def __init__(self, plant: MultibodyPlant, inspector, object_bodies: list[int]):
        super().__init__()
        gripper = plant.GetModelInstanceByName("gripper")
        self._fingers = [int(plant.GetBodyByName(name, gripper).index()) for name in FINGER_BODIES]
        self._objects = list(object_bodies)
        self._plant = plant
        self._inspector = inspector
        self._contacts = self.DeclareAbstractInputPort(
            "contact_results", AbstractValue.Make(ContactResults())
        )
        grasped = self.DeclareVectorOutputPort(
            "grasped_body", 1, lambda c, o: o.SetAtIndex(0, float(self._grasped(c)))
        )
        self.DeclareVectorOutputPort(  # from the cached grasped_body: contacts read once
            "grasp", 1, lambda c, o: o.SetAtIndex(0, float(grasped.Eval(c)[0] >= 0))
        )

    def _body(self, geometry_id) -> int:
        return int(self._plant.GetBodyFromFrameId(self._inspector.GetFrameId(geometry_id)).index())

    def touching(self, results: ContactResults) -> set[frozenset[int]]:
        """Pairs of bodies in contact (as frozensets of BodyIndex values)."""
        pairs = set()
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            pairs.add(frozenset((int(info.bodyA_index()), int(info.bodyB_index()))))
        for i in range(results.num_hydroelastic_contacts()):
            surface = results.hydroelastic_contact_info(i).contact_surface()
            pairs.add(frozenset((self._body(surface.id_M()), self._body(surface.id_N()))))
        return pairs

    def _grasped(self, context) -> int:
        pairs = self.touching(self._contacts.Eval(context))
        for obj in self._objects:
            if all(frozenset((finger, obj)) in pairs for finger in self._fingers):
                return obj
        return -1


class TabletopRenderer:
    """The two colour cameras, in a kinematic diagram of the same models (see module doc).

    `render(positions)` takes the physics plant's positions and returns the images,
    (cameras, H, W, 3) uint8, in the scenario's camera order (front-left, front-right).
    With `colour_switch`, `red_looks_blue` draws the red cube blue (the colour-switching
    task): a render-only blue twin takes its place. Each body's perception geometries are
    merged into one mesh per colour (`merge_perception_geometry`)."""

    def __init__(
        self,
        config: TabletopConfig,
        objects: list[str],
        physics_plant: MultibodyPlant,
        colour_switch: bool = False,
        merge_geometry: bool = True,
    ):
        # Mesa's software rasteriser (llvmpipe) splits each frame over worker threads; for
        # 64x64 images the hand-offs cost more than they save (make bench: ~20% faster
        # without). Takes effect only if no GL context exists yet in this process.
        os.environ.setdefault("LP_NUM_THREADS", "0")
        scenario = tabletop_scenario(config, objects)
        if colour_switch:
            scenario.directives.append(
                _object_directive(COLOUR_TWIN, OBJECT_FILES["blue_cube"], len(objects), "blue_cube")
            )
        builder = DiagramBuilder()
        plant, scene_graph = add_plant(builder, scenario)
        if merge_geometry:
            merge_perception_geometry(plant, scene_graph)
        self.cameras = list(scenario.cameras)
        for name in self.cameras:
            add_rgbd_camera(builder, plant, scene_graph, name, scenario.cameras[name])
        self._diagram = builder.Build()
        self._context = self._diagram.CreateDefaultContext()
        self._plant = plant
        self._plant_context = plant.GetMyMutableContextFromRoot(self._context)
        self._ports = [self._diagram.GetOutputPort(f"{n}.rgb_image") for n in self.cameras]
        self._rows = _position_map(physics_plant, plant)
        self._positions = plant.GetPositions(self._plant_context)
        self._twin = None
        if colour_switch:
            self._twin = plant.GetBodyByName("blue_cube", plant.GetModelInstanceByName(COLOUR_TWIN))
        self._hidden = RigidTransform([0.0, 0.0, -5.0])

    def render(self, positions: np.ndarray, red_looks_blue: bool = False) -> np.ndarray:
        q = self._positions
        q[self._rows] = positions
        self._plant.SetPositions(self._plant_context, q)
        if red_looks_blue and self._twin is None:
            raise ValueError("red_looks_blue needs a renderer made with colour_switch=True")
        if self._twin is not None:
            red = self._plant.GetBodyByName("red_cube")
            X_red = self._plant.GetFreeBodyPose(self._plant_context, red)
            shown, hidden = (self._twin, red) if red_looks_blue else (red, self._twin)
            self._plant.SetFreeBodyPose(self._plant_context, shown, X_red)
            self._plant.SetFreeBodyPose(self._plant_context, hidden, self._hidden)
        return np.stack([np.array(p.Eval(self._context).data[..., :3]) for p in self._ports])


def _position_map(source: MultibodyPlant, target: MultibodyPlant) -> np.ndarray:
    """Index into target's positions of each of source's positions (same model names)."""
    rows = np.zeros(source.num_positions(), dtype=int)
    for joint_index in source.GetJointIndices():
        joint = source.get_joint(joint_index)
        if joint.num_positions() == 0:
            continue
        instance = target.GetModelInstanceByName(
            source.GetModelInstanceName(joint.model_instance())
        )
        twin = target.GetJointByName(joint.name(), instance)
        start, size = joint.position_start(), joint.num_positions()
        rows[start : start + size] = np.arange(twin.position_start(), twin.position_start() + size)
    return rows


def merge_perception_geometry(plant: MultibodyPlant, scene_graph) -> int:
    """Replaces the perception geometries of each body by one mesh per colour: the images
    are the same, but each VTK actor costs ~0.2 ms per small render whatever its size.
    Returns the number of perception geometries left."""
    inspector = scene_graph.model_inspector()
    groups: dict[tuple, list] = {}
    for geometry in inspector.GetAllGeometryIds(Role.kPerception):
        rgba = inspector.GetPerceptionProperties(geometry).GetPropertyOrDefault(
            "phong", "diffuse", Rgba(0.9, 0.9, 0.9, 1.0)
        )
        key = (inspector.GetFrameId(geometry), tuple(rgba.rgba))
        groups.setdefault(key, []).append(geometry)
    source = plant.get_source_id()
    for (frame, _), members in groups.items():
        if len(members) == 1:
            continue
        parts = []
        for geometry in members:
            part = _shape_mesh(inspector.GetShape(geometry))
            parts.append(part.apply_transform(inspector.GetPoseInFrame(geometry).GetAsMatrix4()))
        merged = trimesh.util.concatenate(parts)
        merged.unmerge_vertices()  # flat shading: each vertex takes its face's normal
        name = f"{inspector.GetName(members[0])}_merged"
        obj = MemoryFile(
            trimesh.exchange.obj.export_obj(merged, include_normals=True), ".obj", name
        )
        properties = PerceptionProperties(inspector.GetPerceptionProperties(members[0]))
        for geometry in members:
            scene_graph.RemoveRole(source, geometry, Role.kPerception)
        instance = GeometryInstance(RigidTransform(), Mesh(InMemoryMesh(mesh_file=obj), 1.0), name)
        instance.set_perception_properties(properties)
        scene_graph.RegisterGeometry(source, frame, instance)
    return len(inspector.GetAllGeometryIds(Role.kPerception))


def _shape_mesh(shape) -> trimesh.Trimesh:
    """A triangle mesh of a Box, Cylinder, Sphere or Mesh (file) shape, in its frame."""
    if isinstance(shape, Box):
        return trimesh.creation.box(shape.size())
    if isinstance(shape, Cylinder):
        return trimesh.creation.cylinder(shape.radius(), shape.length(), sections=24)
    if isinstance(shape, Sphere):
        return trimesh.creation.icosphere(2, shape.radius())
    if isinstance(shape, Mesh) and shape.source().is_path():
        mesh = trimesh.load(shape.source().path(), force="mesh")
        return mesh.apply_scale(shape.scale3())
    raise ValueError(f"cannot merge a {type(shape).__name__} perception geometry")
