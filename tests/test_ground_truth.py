"""Ground-truth flow and visibility: hand-made cases and the Baxter station."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import CameraInfo

from diagrams.sim.ground_truth import (
    add_flow_ground_truth,
    add_goal_association,
    rigid_flow,
    visibility,
)
from diagrams.sim.motions import SinusoidalJointVelocity
from diagrams.sim.scenarios import load_scenario
from diagrams.sim.sensors import depth_to_organized_cloud
from diagrams.sim.station import link_label_table, make_station

INFO = CameraInfo(8, 6, 10.0, 10.0, 4.0, 3.0)


def pose(rpy=(0, 0, 0), xyz=(0, 0, 0)) -> np.ndarray:
    return RigidTransform(RollPitchYaw(*rpy), xyz).GetAsMatrix4()


def test_flow_is_the_rigid_motion_of_each_body():
    depth = np.full((6, 8), 2.0, np.float32)
    depth[0, 0] = np.inf  # no return
    cloud = depth_to_organized_cloud(depth, INFO)
    bodies = np.zeros((6, 8), np.int64)
    bodies[:, 4:] = 1  # body 1 moves
    bodies[3:, :4] = 2  # body 2 stays
    X_t = np.stack([np.eye(4), pose((0.1, 0.2, 0.3), (0.1, 0, 1.8)), pose(xyz=(0, 0, 2))])
    X_tk = X_t.copy()
    X_tk[1] = pose((0.15, 0.1, 0.35), (0.13, -0.02, 1.7))
    flow = rigid_flow(cloud, bodies, X_t, X_tk)
    motion = X_tk[1] @ np.linalg.inv(X_t[1])
    x = cloud[:, bodies == 1].astype(np.float64)
    expected = motion[:3, :3] @ x + motion[:3, 3:] - x
    np.testing.assert_allclose(flow[:, bodies == 1], expected, atol=1e-6)
    np.testing.assert_array_equal(flow[:, bodies == 2], 0.0)  # a body that does not move
    np.testing.assert_array_equal(flow[:, bodies == 0], 0.0)  # background


def test_visibility_flags_occlusion_and_leaving_the_image():
    depth_t = np.full((6, 8), 2.0, np.float32)
    cloud = depth_to_organized_cloud(depth_t, INFO)
    bodies_t = np.ones((6, 8), np.int64)
    flow = np.zeros_like(cloud)
    flow[0, :, 6:] = 1.0  # columns 6, 7 move 1 m right: out of the image
    # at t+k body 2 covers the left half, 0.5 m nearer: body 1 is hidden there
    depth_tk = depth_t.copy()
    bodies_tk = bodies_t.copy()
    depth_tk[:, :3], bodies_tk[:, :3] = 1.5, 2
    visible = visibility(cloud, bodies_t, flow, depth_tk, bodies_tk, INFO, window=0)
    assert not visible[:, :3].any()  # occluded by body 2
    assert visible[:, 3:6].all()  # still seen
    assert not visible[:, 6:].any()  # left the image
    # a 1-pixel search window finds the column-3 points next to body 2's edge
    assert visibility(cloud, bodies_t, flow, depth_tk, bodies_tk, INFO, window=1)[:, 2].all()


def test_flow_system_moves_points_onto_their_links():
    """In a running station, the points seen k frames ago, moved by the system's flow, lie
    on the surface of their link (collision = visual shapes in the primitive variant)."""
    scenario = load_scenario("baxter")
    builder = DiagramBuilder()
    station = builder.AddSystem(make_station(scenario))
    motion = builder.AddSystem(SinusoidalJointVelocity(np.full(7, 0.5), frequency=1.0))
    builder.Connect(motion.get_output_port(), station.GetInputPort("baxter.velocity_command"))
    flow_system = add_flow_ground_truth(builder, station, scenario, "camera0", k=2, period=1 / 30)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    plant = station.GetSubsystemByName("plant")
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    simulator.AdvanceTo(0.3)  # the state frame 9 (t = 0.3) is rendered from
    frame_positions = plant.GetPositions(plant_context).copy()
    simulator.AdvanceTo(0.3 + 1e-9)  # 10 frames; the system just stored frame 9
    # the plant stepped on in the same event (5 ms, mm at these speeds): back to frame 9
    plant.SetPositions(plant_context, frame_positions)
    system_context = flow_system.GetMyContextFromRoot(context)
    flow = flow_system.GetOutputPort("flow").Eval(system_context)
    visible = flow_system.GetOutputPort("visibility").Eval(system_context)
    history = system_context.get_abstract_state(0).get_value()
    cloud_then, bodies_then = history[0][0], history[0][1]
    station_context = station.GetMyContextFromRoot(context)
    query = station.GetOutputPort("query_object").Eval(station_context)
    X_WC = station.GetOutputPort("camera0.X_WC").Eval(station_context)
    arm = bodies_then > 0
    assert np.linalg.norm(flow[:, arm], axis=0).mean() > 0.005  # it moved
    assert visible[arm].mean() > 0.8
    rows, cols = np.nonzero(arm)
    pick = np.random.default_rng(0).choice(len(rows), 400, replace=False)
    for i in pick:
        r, c = rows[i], cols[i]
        p_W = X_WC @ (cloud_then[:, r, c] + flow[:, r, c]).astype(float)
        own = _bodies_of_label(plant, scenario, bodies_then[r, c])
        distances = [
            abs(d.distance)
            for d in query.ComputeSignedDistanceToPoint(p_W, 0.05)
            if plant.GetBodyFromFrameId(query.inspector().GetFrameId(d.id_G)).index() in own
        ]
        assert min(distances) < 2e-3  # on the surface of its own link


def _bodies_of_label(plant, scenario, body):
    """The bodies that share the link label of `body`."""
    table = link_label_table(plant, scenario.labelled_joints)
    name = plant.get_body(BodyIndex(int(body))).scoped_name().get_full()
    (label,) = [k for k, names in table.items() if name in names]
    return {plant.GetBodyByName(n.split("::")[1]).index() for n in table[label]}


@pytest.mark.parametrize("window", [0, 2])
def test_static_scene_is_fully_visible_with_zero_flow(window):
    depth = np.full((6, 8), 1.0, np.float32)
    cloud = depth_to_organized_cloud(depth, INFO)
    bodies = np.ones((6, 8), np.int64)
    X = np.stack([np.eye(4), pose(xyz=(0, 0, 1))])
    flow = rigid_flow(cloud, bodies, X, X)
    np.testing.assert_array_equal(flow, 0.0)
    assert visibility(cloud, bodies, flow, depth, bodies, INFO, window=window).all()


def test_goal_association_moves_each_link_s_points_with_its_goal_pose():
    scenario = load_scenario("baxter")
    builder = DiagramBuilder()
    station = builder.AddSystem(make_station(scenario))
    association = add_goal_association(builder, station, scenario, "camera0")
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    station_context = station.GetMyContextFromRoot(context)
    cloud = station.GetOutputPort("camera0.point_cloud").Eval(station_context)
    labels = station.GetOutputPort("camera0.label_image").Eval(station_context).data[..., 0]
    target = association.get_output_port()
    np.testing.assert_array_equal(target.Eval(association.GetMyContextFromRoot(context)), cloud)
    now = association.link_poses(
        station.GetOutputPort("camera0.X_WC").Eval(station_context),
        station.GetOutputPort("body_poses").Eval(station_context),
    )
    goal = now.copy()
    shift = np.array([0.01, -0.02, 0.03])
    goal[7, :3, 3] += shift  # the hand, 1 / -2 / 3 cm further in the camera frame
    association.set_goal(association.GetMyMutableContextFromRoot(context), goal)
    moved = target.Eval(association.GetMyContextFromRoot(context)) - cloud
    hand = labels == 7
    assert hand.sum() > 100
    np.testing.assert_allclose(moved[:, hand], np.tile(shift[:, None], hand.sum()), atol=1e-5)
    np.testing.assert_array_equal(moved[:, ~hand], 0.0)
