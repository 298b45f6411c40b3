"""The shipped robot and object models against the real robots' descriptions.

Expected values are copied from RethinkRobotics' baxter_description / sawyer_description
(see shared ROBOTS.md); forward kinematics is recomputed here by hand with the URDF
convention child = T(xyz) · Rz(yaw) Ry(pitch) Rx(roll) · Rz(q)."""

import numpy as np
import pytest
from pydrake.geometry import Box, Role, Sphere
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.framework import DiagramBuilder

from diagrams.sim.model_assets import MODELS_DIR, make_parser

PI2 = 1.57079632679

# joint: (parent, child, xyz, rpy, lower, upper, velocity, effort, child mass)
BAXTER_RIGHT = {
    "right_s0": (
        "right_arm_mount",
        "right_upper_shoulder",
        (0.055695, 0, 0.011038),
        (0, 0, 0),
        -1.70168,
        1.70168,
        2.5,
        60,
        5.70044,
    ),
    "right_s1": (
        "right_upper_shoulder",
        "right_lower_shoulder",
        (0.069, 0, 0.27035),
        (-PI2, 0, 0),
        -2.147,
        1.047,
        2.5,
        60,
        3.22698,
    ),
    "right_e0": (
        "right_lower_shoulder",
        "right_upper_elbow",
        (0.102, 0, 0),
        (PI2, 0, PI2),
        -3.05418,
        3.05418,
        2.5,
        60,
        4.31272,
    ),
    "right_e1": (
        "right_upper_elbow",
        "right_lower_elbow",
        (0.069, 0, 0.26242),
        (-PI2, -PI2, 0),
        -0.05,
        2.618,
        2.5,
        60,
        2.07206,
    ),
    "right_w0": (
        "right_lower_elbow",
        "right_upper_forearm",
        (0.10359, 0, 0),
        (PI2, 0, PI2),
        -3.059,
        3.059,
        5.0,
        20,
        2.24665,
    ),
    "right_w1": (
        "right_upper_forearm",
        "right_lower_forearm",
        (0.01, 0, 0.2707),
        (-PI2, -PI2, 0),
        -1.5708,
        2.094,
        5.0,
        20,
        1.60979,
    ),
    "right_w2": (
        "right_lower_forearm",
        "right_wrist",
        (0.115975, 0, 0),
        (PI2, 0, PI2),
        -3.059,
        3.059,
        5.0,
        20,
        0.35093,
    ),
}
BAXTER_MOUNT = ((0.024645, -0.219645, 0.118588), (0, 0, -0.7854))
BAXTER_HAND = ((0, 0, 0.11355), (0, 0, 0))
SAWYER = {
    "right_j0": (
        "right_arm_base_link",
        "right_l0",
        (0, 0, 0.08),
        (0, 0, 0),
        -3.0503,
        3.0503,
        1.74,
        80,
        5.3213,
    ),
    "right_j1": (
        "right_l0",
        "right_l1",
        (0.081, 0.05, 0.237),
        (-PI2, PI2, 0),
        -3.8095,
        2.2736,
        1.328,
        80,
        4.505,
    ),
    "right_j2": (
        "right_l1",
        "right_l2",
        (0, -0.14, 0.1425),
        (PI2, 0, 0),
        -3.0426,
        3.0426,
        1.957,
        40,
        1.745,
    ),
    "right_j3": (
        "right_l2",
        "right_l3",
        (0, -0.042, 0.26),
        (-PI2, 0, 0),
        -3.0439,
        3.0439,
        1.957,
        40,
        2.5097,
    ),
    "right_j4": (
        "right_l3",
        "right_l4",
        (0, -0.125, -0.1265),
        (PI2, 0, 0),
        -2.9761,
        2.9761,
        3.485,
        9,
        1.1136,
    ),
    "right_j5": (
        "right_l4",
        "right_l5",
        (0, 0.031, 0.275),
        (-PI2, 0, 0),
        -2.9761,
        2.9761,
        3.485,
        9,
        1.5625,
    ),
    "right_j6": (
        "right_l5",
        "right_l6",
        (0, -0.11, 0.1053),
        (-PI2, -0.17453, 3.1416),
        -4.7124,
        4.7124,
        4.545,
        9,
        0.3292,
    ),
}
SAWYER_HAND = ((0, 0, 0.0245), (0, 0, PI2))


def rot(axis: int, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


def urdf_transform(xyz, rpy, q=0.0) -> np.ndarray:
    T = np.eye(4)
    roll, pitch, yaw = rpy
    T[:3, :3] = rot(2, yaw) @ rot(1, pitch) @ rot(0, roll) @ rot(2, q)
    T[:3, 3] = xyz
    return T


def load(relative: str, weld: str) -> MultibodyPlant:
    plant = MultibodyPlant(0.0)
    make_parser(plant).AddModels(str(MODELS_DIR / relative))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(weld), RigidTransform())
    plant.Finalize()
    return plant


@pytest.fixture(scope="module")
def baxter():
    return load("baxter/baxter.urdf", "base")


@pytest.fixture(scope="module")
def sawyer():
    return load("sawyer/sawyer.urdf", "base")


@pytest.mark.parametrize("robot,table", [("baxter", BAXTER_RIGHT), ("sawyer", SAWYER)])
def test_joints_limits_chain_and_masses_match_the_description(robot, table, request):
    plant = request.getfixturevalue(robot)
    for name, (parent, child, _, _, lower, upper, velocity, effort, mass) in table.items():
        joint = plant.GetJointByName(name)
        assert joint.type_name() == "revolute"
        assert joint.parent_body().name() == parent
        assert joint.child_body().name() == child
        assert joint.position_lower_limits()[0] == pytest.approx(lower, abs=1e-4)
        assert joint.position_upper_limits()[0] == pytest.approx(upper, abs=1e-4)
        assert joint.velocity_upper_limits()[0] == pytest.approx(velocity)
        actuator = plant.GetJointActuatorByName(f"{name}_motor")
        assert actuator.effort_limit() == pytest.approx(effort)
        assert plant.GetBodyByName(child).default_mass() == pytest.approx(mass, rel=1e-4)


def test_baxter_has_both_arms_head_and_pedestal(baxter):
    for side in ("right", "left"):
        for link in [
            "arm_mount",
            "upper_shoulder",
            "lower_shoulder",
            "upper_elbow",
            "lower_elbow",
            "upper_forearm",
            "lower_forearm",
            "wrist",
            "hand",
        ]:
            assert baxter.HasBodyNamed(f"{side}_{link}")
        for joint in ["s0", "s1", "e0", "e1", "w0", "w1", "w2"]:
            assert baxter.GetJointByName(f"{side}_{joint}").default_damping() == pytest.approx(0.7)
    assert baxter.GetJointByName("head_pan").position_upper_limits()[0] == pytest.approx(PI2)
    assert baxter.GetBodyByName("pedestal").default_mass() == pytest.approx(60.864, rel=1e-4)
    assert baxter.GetBodyByName("torso").default_mass() == pytest.approx(35.336, rel=1e-4)
    assert baxter.num_actuators() == 15


def test_baxter_left_arm_mirrors_the_right(baxter):
    context = baxter.CreateDefaultContext()
    X_right = baxter.EvalBodyPoseInWorld(context, baxter.GetBodyByName("right_arm_mount"))
    X_left = baxter.EvalBodyPoseInWorld(context, baxter.GetBodyByName("left_arm_mount"))
    mirrored = X_right.translation() * [1, -1, 1]
    np.testing.assert_allclose(X_left.translation(), mirrored, atol=1e-9)


def chain_pose(table, prefix_transforms, q, suffix):
    T = np.eye(4)
    for xyz, rpy in prefix_transforms:
        T = T @ urdf_transform(xyz, rpy)
    for (_, _, xyz, rpy, *_), qi in zip(table.values(), q, strict=True):
        T = T @ urdf_transform(xyz, rpy, qi)
    return T @ urdf_transform(*suffix)


@pytest.mark.parametrize(
    "robot,table,prefix,hand,suffix",
    [
        ("baxter", BAXTER_RIGHT, [BAXTER_MOUNT], "right_hand", BAXTER_HAND),
        ("sawyer", SAWYER, [], "right_hand", SAWYER_HAND),
    ],
)
def test_hand_pose_matches_forward_kinematics_by_hand(robot, table, prefix, hand, suffix, request):
    plant = request.getfixturevalue(robot)
    context = plant.CreateDefaultContext()
    rng = np.random.default_rng(0)
    configurations = [np.zeros(7)] + [
        rng.uniform([t[4] for t in table.values()], [t[5] for t in table.values()])
        for _ in range(4)
    ]
    for q in configurations:
        for name, qi in zip(table, q, strict=True):
            plant.GetJointByName(name).set_angle(context, qi)
        X_WH = plant.EvalBodyPoseInWorld(context, plant.GetBodyByName(hand)).GetAsMatrix4()
        np.testing.assert_allclose(X_WH, chain_pose(table, prefix, q, suffix), atol=1e-9)


def test_baxter_neutral_hand_position(baxter):
    """The neutral pose puts the right hand forward (+x) and to the right (-y) of the torso."""
    context = baxter.CreateDefaultContext()
    for name, q in zip(BAXTER_RIGHT, [0, -0.55, 0, 0.75, 0, 1.26, 0], strict=True):
        baxter.GetJointByName(name).set_angle(context, q)
    p = baxter.EvalBodyPoseInWorld(context, baxter.GetBodyByName("right_hand")).translation()
    assert p[0] > 0.5 and p[1] < -0.7 and 0.1 < p[2] < 0.3


def load_with_scene_graph(relative):
    """The model's plant and a function body name -> its collision shapes."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    make_parser(plant).AddModels(str(MODELS_DIR / relative))
    plant.Finalize()
    inspector = scene_graph.model_inspector()

    def shapes_of(body_name):
        frame = plant.GetBodyFrameIdOrThrow(plant.GetBodyByName(body_name).index())
        return [inspector.GetShape(g) for g in inspector.GetGeometries(frame, Role.kProximity)]

    return plant, shapes_of


def test_gripper_stroke_pads_and_tool_centre_point():
    plant, shapes_of = load_with_scene_graph("robotiq_2f85/robotiq_2f85.urdf")
    fingers = [plant.GetJointByName(f"{side}_finger_joint") for side in ("left", "right")]
    stroke = sum(j.position_upper_limits()[0] - j.position_lower_limits()[0] for j in fingers)
    assert stroke == pytest.approx(0.085)
    for side in ("left", "right"):
        (pad,) = shapes_of(f"{side}_finger")
        assert isinstance(pad, Box)
        np.testing.assert_allclose(
            [pad.width(), pad.depth(), pad.height()], [0.022, 0.00635, 0.0375]
        )
    context = plant.CreateDefaultContext()
    X_BT = plant.CalcRelativeTransform(
        context, plant.GetFrameByName("robotiq_base"), plant.GetFrameByName("tcp")
    )
    np.testing.assert_allclose(X_BT.translation(), [0, 0, 0.145])


@pytest.mark.parametrize(
    "name,size",
    [("red_cube", 0.05), ("blue_cube", 0.05), ("yellow_cube", 0.06), ("yellow_ball", 0.02)],
)
def test_objects_have_their_sizes(name, size):
    plant, shapes_of = load_with_scene_graph(f"objects/{name}.sdf")
    (shape,) = shapes_of(name)
    if isinstance(shape, Sphere):
        assert shape.radius() == pytest.approx(size)
    else:
        np.testing.assert_allclose([shape.width(), shape.depth(), shape.height()], [size] * 3)
    assert plant.GetBodyByName(name).default_mass() > 0
