"""Stations: one Diagram per scenario, with stable exported port names.

`make_station(scenario)` builds the plant from the scenario's directives, sets PD gains on
every actuator, adds the joint-velocity driver and the RGB-D cameras (which render a
kinematic copy of the models in a scene graph of their own, `add_render_scene`), and
exports:

  <robot>.velocity_command   in   commanded joints' velocities (rad/s), driver order
  <robot>.state              out  the robot model instance's plant state [q; v]
  <robot>.joint_state        out  [q; v] of the commanded joints only, driver order
  <robot>.commanded_position out  the driver's position targets of the commanded joints
  <robot>.commanded_velocity out  the velocities the driver applied (after clipping)
  body_poses                 out  every body's X_WB (std::vector<RigidTransform>)
  body_spatial_velocities    out  every body's V_WB (std::vector<SpatialVelocity>)
  plant_state                out  the whole plant's state [q; v]
  contact_results            out  the plant's ContactResults
  query_object               out  the physics SceneGraph's QueryObject
  <camera>.rgb_image         out  ImageRgba8U
  <camera>.depth_image       out  ImageDepth32F, metres
  <camera>.label_image       out  ImageLabel16I, link labels, 0 = background
  <camera>.point_cloud       out  float32 (3, H, W), camera frame, invalid = 0
  <camera>.X_WC              out  RigidTransform of the camera's optical frame in world

where <robot> is the model instance of the driver's joints (e.g. `baxter`).
"""

from __future__ import annotations

import copy

import numpy as np
from pydrake.geometry import (
    MakeRenderEngineVtk,
    Meshcat,
    MeshcatPointCloudVisualizer,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    PerceptionProperties,
    RenderEngineVtkParams,
    RenderLabel,
    Role,
    RoleAssign,
    SceneGraph,
)
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.parsing import ModelDirectives, ProcessModelDirectives
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant
from pydrake.multibody.tree import (
    BodyIndex,
    JointActuatorIndex,
    ModelInstanceIndex,
    PdControllerGains,
)
from pydrake.perception import BaseField, DepthImageToPointCloud
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import MatrixGain
from pydrake.systems.rendering import MultibodyPositionToGeometryPose
from pydrake.systems.sensors import CameraConfig, CameraInfo, PixelType, RgbdSensor

from diagrams.sim.drivers import JointVelocityDriver, gravity_compensation
from diagrams.sim.model_assets import make_parser, to_realistic
from diagrams.sim.scenarios import Scenario, ScenarioError
from diagrams.sim.sensors import LinkLabelImage, OrganizedPointCloud


def make_station(scenario: Scenario, meshcat: Meshcat | None = None) -> Diagram:
    """Builds the scenario's station as one Diagram named `station` (see module doc)."""
    builder = DiagramBuilder()
    plant, scene_graph = add_plant(builder, scenario)
    robot = add_joint_velocity_driver(builder, plant, scenario)
    if scenario.cameras:
        render_plant, render_graph = add_render_scene(builder, plant, scenario)
        add_link_labels(render_plant, render_graph, scenario.labelled_joints)
        for name, camera in scenario.cameras.items():
            add_rgbd_camera(builder, render_plant, render_graph, name, camera)
    builder.ExportOutput(plant.get_body_poses_output_port(), "body_poses")
    builder.ExportOutput(plant.get_body_spatial_velocities_output_port(), "body_spatial_velocities")
    builder.ExportOutput(plant.get_contact_results_output_port(), "contact_results")
    builder.ExportOutput(plant.get_state_output_port(), "plant_state")
    builder.ExportOutput(scene_graph.get_query_output_port(), "query_object")
    if meshcat is not None:
        add_meshcat_visualization(builder, scene_graph, meshcat, list(scenario.cameras))
    diagram = builder.Build()
    diagram.set_name("station")
    diagram.robot_name = robot
    return diagram


def add_plant(builder: DiagramBuilder, scenario: Scenario) -> tuple[MultibodyPlant, SceneGraph]:
    """Adds the plant and scene graph, loads the directives (in the scenario's visual
    variant), sets PD gains and initial positions, and finalizes the plant."""
    plant, scene_graph = AddMultibodyPlant(scenario.plant_config, builder)
    load_models(plant, scenario)
    set_pd_gains(plant, scenario)
    plant.Finalize()
    for i in plant.GetJointActuatorIndices():
        actuator = plant.get_joint_actuator(i)
        if not actuator.has_controller() and actuator.joint().name() not in scenario.force_joints:
            raise ScenarioError(f"actuator {actuator.name()!r} has no PD gains")
    for joint_name, position in scenario.initial_positions.items():
        _joint(plant, joint_name).set_default_positions([position])
    return plant, scene_graph


def load_models(plant: MultibodyPlant, scenario: Scenario) -> None:
    """Loads the scenario's directives, in its visual variant, into an unfinalized plant."""
    directives = scenario.directives
    realistic = None
    if scenario.visual_variant == "realistic":
        from diagrams.sim.realistic_models import realistic_package

        realistic = realistic_package(scenario.mesh_decimation)
        directives = to_realistic(directives, realistic)
    parser = make_parser(plant, realistic)
    try:
        ProcessModelDirectives(ModelDirectives(directives=directives), plant, parser)
    except RuntimeError as error:
        raise ScenarioError(f"scenario {scenario.name!r}: {error}") from error


def add_render_scene(
    builder: DiagramBuilder, plant: MultibodyPlant, scenario: Scenario
) -> tuple[MultibodyPlant, SceneGraph]:
    """The cameras' scene: a kinematic copy of the scenario's models (a plant outside the
    diagram: geometry only, no state) in a scene graph of its own, posed from `plant`'s
    state whenever a camera renders. A renderer in the physics scene graph would have its
    poses updated at every physics step (measured on the Baxter: 11.9 against 8.5 ms of
    physics per 1/30 s control step)."""
    render_graph = builder.AddSystem(SceneGraph())
    render_graph.set_name("render_scene_graph")
    render_plant = MultibodyPlant(0.0)
    render_plant.RegisterAsSourceForSceneGraph(render_graph)
    load_models(render_plant, scenario)
    render_plant.Finalize()
    to_poses = builder.AddSystem(
        MultibodyPositionToGeometryPose(render_plant, input_multibody_state=True)
    )
    to_poses.set_name("render_poses")
    builder.Connect(plant.get_state_output_port(), to_poses.get_input_port())
    builder.Connect(
        to_poses.get_output_port(), render_graph.get_source_pose_port(render_plant.get_source_id())
    )
    return render_plant, render_graph


def _joint(plant: MultibodyPlant, name: str):
    if not plant.HasJointNamed(name):
        raise ScenarioError(f"the plant has no joint named {name!r}")
    return plant.GetJointByName(name)


def set_pd_gains(plant: MultibodyPlant, scenario: Scenario) -> None:
    """Gives every actuator PD gains (scenario.gains by joint name, else default_gains),
    except those of scenario.force_joints.

    Iterates all actuators: before Finalize, GetJointActuatorIndices(instance) is empty."""
    unknown = set(scenario.gains)
    for i in range(plant.num_actuators()):
        actuator = plant.get_mutable_joint_actuator(JointActuatorIndex(i))
        name = actuator.joint().name()
        if name in scenario.force_joints:
            continue
        gains = scenario.gains.get(name, scenario.default_gains)
        unknown.discard(name)
        actuator.set_controller_gains(PdControllerGains(p=gains.kp, d=gains.kd))
    if unknown:
        raise ScenarioError(f"gains name joints that are not actuated: {sorted(unknown)}")


def add_joint_velocity_driver(
    builder: DiagramBuilder, plant: MultibodyPlant, scenario: Scenario
) -> str:
    """Adds the JointVelocityDriver ("driver"), wires it to every desired_state input and
    exports the robot's ports; returns the robot's model-instance name (that of the first
    driver joint: a gripper's joints may follow the arm's)."""
    config = scenario.driver
    if not config.joints:
        raise ScenarioError(f"scenario {scenario.name!r} names no driver joints")
    joints = [_joint(plant, name) for name in config.joints]
    instance = joints[0].model_instance()
    robot = plant.GetModelInstanceName(instance)
    actuated = [plant.get_joint_actuator(i).joint() for i in plant.GetJointActuatorIndices()]
    initial = np.array([j.default_positions()[0] for j in actuated])
    driver = builder.AddSystem(
        JointVelocityDriver(
            plant, config.joints, initial, config.control_period, config.velocity_scale
        )
    )
    driver.set_name("driver")
    for i in range(plant.num_model_instances()):
        instance_i = ModelInstanceIndex(i)
        if plant.num_actuators(instance_i) == 0:
            continue
        name = plant.GetModelInstanceName(instance_i)
        builder.Connect(
            driver.GetOutputPort(f"desired_state_{name}"),
            plant.get_desired_state_input_port(instance_i),
        )
    if scenario.gravity_compensation:
        compensation = builder.AddSystem(gravity_compensation(plant))
        compensation.set_name("gravity_compensation")
        builder.Connect(plant.get_state_output_port(), compensation.get_input_port())
        builder.Connect(compensation.get_output_port(), plant.get_actuation_input_port())
    builder.ExportInput(driver.get_input_port(0), f"{robot}.velocity_command")
    builder.ExportOutput(plant.get_state_output_port(instance), f"{robot}.state")
    builder.ExportOutput(driver.GetOutputPort("commanded_position"), f"{robot}.commanded_position")
    builder.ExportOutput(driver.GetOutputPort("commanded_velocity"), f"{robot}.commanded_velocity")
    selector = builder.AddSystem(MatrixGain(_joint_state_selection(plant, joints)))
    selector.set_name("joint_state_selector")
    builder.Connect(plant.get_state_output_port(), selector.get_input_port())
    builder.ExportOutput(selector.get_output_port(), f"{robot}.joint_state")
    return robot


def _joint_state_selection(plant: MultibodyPlant, joints) -> np.ndarray:
    """Matrix mapping the plant's full state [q; v] to [q_j; v_j] of `joints`."""
    m, nq = len(joints), plant.num_positions()
    selection = np.zeros((2 * m, nq + plant.num_velocities()))
    for row, joint in enumerate(joints):
        selection[row, joint.position_start()] = 1.0
        selection[m + row, nq + joint.velocity_start()] = 1.0
    return selection


def body_link_labels(plant: MultibodyPlant, labelled_joints: list[str]) -> np.ndarray:
    """The link label of every body (indexed by BodyIndex): k >= 1 for the bodies moved by
    labelled_joints[k-1] and by no later joint of the list, 0 for all others."""
    labels = np.zeros(plant.num_bodies(), dtype=np.int64)
    for k, name in enumerate(labelled_joints, start=1):
        joint = _joint(plant, name)
        for body in plant.GetBodiesKinematicallyAffectedBy([joint.index()]):
            labels[int(body)] = k
    return labels


def link_label_table(plant: MultibodyPlant, labelled_joints: list[str]) -> dict[int, list[str]]:
    """Label -> scoped names ('model::body') of the bodies it marks (see body_link_labels);
    label 0 also marks the background in images."""
    labels = body_link_labels(plant, labelled_joints)
    table: dict[int, list[str]] = {k: [] for k in range(len(labelled_joints) + 1)}
    for index, label in enumerate(labels):
        table[int(label)].append(plant.get_body(BodyIndex(index)).scoped_name().get_full())
    return table


def assign_render_labels(
    plant: MultibodyPlant, scene_graph: SceneGraph, body_labels: np.ndarray
) -> None:
    """Gives every perception geometry of body b the RenderLabel body_labels[b]."""
    inspector = scene_graph.model_inspector()
    for index, label in enumerate(body_labels):
        frame_id = plant.GetBodyFrameIdIfExists(BodyIndex(index))
        if frame_id is None:
            continue
        for geometry in inspector.GetGeometries(frame_id, Role.kPerception):
            props = PerceptionProperties(inspector.GetPerceptionProperties(geometry))
            props.UpdateProperty("label", "id", RenderLabel(int(label)))
            # kReplace is not supported for perception properties: remove, then assign.
            scene_graph.RemoveRole(plant.get_source_id(), geometry, Role.kPerception)
            scene_graph.AssignRole(plant.get_source_id(), geometry, props, RoleAssign.kNew)


def add_link_labels(
    plant: MultibodyPlant, scene_graph: SceneGraph, labelled_joints: list[str]
) -> dict[int, list[str]]:
    """Labels every perception geometry with its body's link label; returns the table."""
    assign_render_labels(plant, scene_graph, body_link_labels(plant, labelled_joints))
    return link_label_table(plant, labelled_joints)


def camera_info(config: CameraConfig) -> CameraInfo:
    """The intrinsics of a CameraConfig's depth camera."""
    _, depth = config.MakeCameras()
    return depth.core().intrinsics()


def add_rgbd_camera(
    builder: DiagramBuilder,
    plant: MultibodyPlant,
    scene_graph: SceneGraph,
    name: str,
    config: CameraConfig,
) -> RgbdSensor:
    """Adds an RgbdSensor (named `name`), its label clean-up and point cloud systems, and
    exports the camera's ports."""
    renderer = config.renderer_name or "default"
    if not scene_graph.HasRenderer(renderer):
        scene_graph.AddRenderer(renderer, MakeRenderEngineVtk(_vtk_params(config)))
    config = copy.copy(config)
    config.renderer_name = renderer
    color, depth = config.MakeCameras()
    base_frame = config.X_PB.base_frame or "world"
    frame = _frame(plant, base_frame)
    X_BodyCamera = frame.GetFixedPoseInBodyFrame() @ config.X_PB.GetDeterministicValue()
    body_frame_id = plant.GetBodyFrameIdOrThrow(frame.body().index())
    sensor = builder.AddSystem(RgbdSensor(body_frame_id, X_BodyCamera, color, depth))
    sensor.set_name(name)
    builder.Connect(scene_graph.get_query_output_port(), sensor.query_object_input_port())
    info = depth.core().intrinsics()
    labels = builder.AddSystem(LinkLabelImage(info.width(), info.height()))
    labels.set_name(f"{name}.labels")
    builder.Connect(sensor.label_image_output_port(), labels.get_input_port())
    cloud = builder.AddSystem(OrganizedPointCloud(info))
    cloud.set_name(f"{name}.point_cloud")
    builder.Connect(sensor.depth_image_32F_output_port(), cloud.get_input_port())
    builder.ExportOutput(sensor.color_image_output_port(), f"{name}.rgb_image")
    builder.ExportOutput(sensor.depth_image_32F_output_port(), f"{name}.depth_image")
    builder.ExportOutput(labels.get_output_port(), f"{name}.label_image")
    builder.ExportOutput(cloud.get_output_port(), f"{name}.point_cloud")
    builder.ExportOutput(sensor.body_pose_in_world_output_port(), f"{name}.X_WC")
    return sensor


def moved_camera_pose(
    X_PC: RigidTransform,
    translation=(0.0, 0.0, 0.0),
    rotation_deg=(0.0, 0.0, 0.0),
    advance: float = 0.0,
) -> RigidTransform:
    """A camera's pose X_PC (in its parent frame P, z its optical axis, as Drake's camera
    frames) moved by `translation` (m, P), `advance` (m, forward along its optical axis)
    and turned about its own position by the roll-pitch-yaw `rotation_deg` (deg, P's
    axes: with P the world, a yaw pans it, positive to the left)."""
    R = RollPitchYaw(np.radians(rotation_deg)).ToRotationMatrix()
    forward = X_PC.rotation().matrix()[:, 2]
    return RigidTransform(
        R @ X_PC.rotation(), X_PC.translation() + np.asarray(translation) + advance * forward
    )


def camera_looking_at(position, aim) -> RigidTransform:
    """A camera pose (x right, y down, z its optical axis, as Drake's camera frames) at
    `position` looking at `aim` (m, in its parent frame), its image upright (the parent's
    z up); ValueError where that is not defined."""
    position, aim = np.asarray(position, float), np.asarray(aim, float)
    forward = aim - position
    if np.linalg.norm(forward) == 0:
        raise ValueError("the camera cannot stand at the point it looks at")
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    if np.linalg.norm(right) < 1e-9:
        raise ValueError("the camera cannot look straight up or down")
    right /= np.linalg.norm(right)
    rotation = RotationMatrix(np.column_stack([right, np.cross(forward, right), forward]))
    return RigidTransform(rotation, position)


def _vtk_params(config: CameraConfig) -> RenderEngineVtkParams:
    renderer_class = config.renderer_class
    if isinstance(renderer_class, RenderEngineVtkParams):
        return renderer_class
    if renderer_class in ("", "RenderEngineVtk"):
        return RenderEngineVtkParams()
    raise ScenarioError(
        f"camera {config.name!r}: renderer_class {renderer_class!r} is not supported; "
        "structdyn renders headless with RenderEngineVtk"
    )


def _frame(plant: MultibodyPlant, scoped_name: str):
    if scoped_name == "world":
        return plant.world_frame()
    model, _, name = scoped_name.rpartition("::")
    if not model or not plant.HasModelInstanceNamed(model):
        raise ScenarioError(f"camera base frame {scoped_name!r} must be 'world' or 'model::frame'")
    instance = plant.GetModelInstanceByName(model)
    if not plant.HasFrameNamed(name, instance):
        raise ScenarioError(f"camera base frame {scoped_name!r} does not exist")
    return plant.GetFrameByName(name, instance)


def add_meshcat_visualization(
    builder: DiagramBuilder, scene_graph: SceneGraph, meshcat: Meshcat, cameras: list[str]
) -> None:
    """Shows the illustration geometry and each camera's coloured point cloud (world frame)
    in Meshcat."""
    MeshcatVisualizer.AddToBuilder(
        builder, scene_graph, meshcat, MeshcatVisualizerParams(publish_period=1 / 30)
    )
    for name in cameras:
        sensor = builder.GetSubsystemByName(name)
        info = sensor.default_depth_render_camera().core().intrinsics()
        to_cloud = builder.AddSystem(
            DepthImageToPointCloud(
                info, PixelType.kDepth32F, 1.0, BaseField.kXYZs | BaseField.kRGBs
            )
        )
        to_cloud.set_name(f"{name}.meshcat_cloud")
        builder.Connect(sensor.depth_image_32F_output_port(), to_cloud.depth_image_input_port())
        builder.Connect(sensor.color_image_output_port(), to_cloud.color_image_input_port())
        builder.Connect(sensor.body_pose_in_world_output_port(), to_cloud.camera_pose_input_port())
        visualizer = builder.AddSystem(
            MeshcatPointCloudVisualizer(meshcat, f"{name}/point_cloud", 1 / 15)
        )
        visualizer.set_name(f"{name}.meshcat_point_cloud")
        builder.Connect(to_cloud.point_cloud_output_port(), visualizer.cloud_input_port())
