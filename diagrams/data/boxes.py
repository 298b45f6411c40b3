"""Pushed boxes for SE3-Nets (thesis 2.4): one or several boxes on a table, hit by a ball,
rendered with exact per-body ground truth.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np
from pydrake.common.schema import Rotation
from pydrake.geometry import Box, Sphere
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import (
    AddMultibodyPlantSceneGraph,
    CoulombFriction,
    ExternallyAppliedSpatialForce,
    MultibodyPlant,
)
from pydrake.multibody.tree import SpatialInertia, UnitInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import CameraConfig

from diagrams.data.common import (
    DatasetConfig,
    RenderScene,
    body_names,
    dataset_meta,
    sequence_rng,
)
from diagrams.data.format import (
    DatasetMeta,
    depth_to_storage,
)
from diagrams.sim.station import (
    camera_info,
    camera_looking_at,
)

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


def sample_box_scene(
    rng, multiple: bool, push_force: tuple[float, float] = DatasetConfig.push_force
) -> BoxSceneParams:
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
    push = push / np.linalg.norm(push) * rng.uniform(*push_force)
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
        return dataset_meta(
            self.config, self.config.scenario, info, [], controls, body_names(plant), labels
        )

    def sequence(self, index: int) -> dict[str, np.ndarray]:
        c = self.config
        rng = sequence_rng(c.seed, index)
        params = sample_box_scene(rng, self.multiple, c.push_force)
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
