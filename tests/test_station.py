"""The Baxter station: ports, the joint-velocity driver, limits and gravity."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from diagrams.sim.station import camera_looking_at

BAXTER_RIGHT_ARM = [
    "right_s0",
    "right_s1",
    "right_e0",
    "right_e1",
    "right_w0",
    "right_w1",
    "right_w2",
]
NEUTRAL = np.array([0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0])
EXPECTED_PORTS = {
    "inputs": {"baxter.velocity_command"},
    "outputs": {
        "baxter.state",
        "baxter.joint_state",
        "baxter.commanded_position",
        "baxter.commanded_velocity",
        "body_poses",
        "query_object",
        "body_spatial_velocities",
        "contact_results",
        "plant_state",
        "camera0.rgb_image",
        "camera0.depth_image",
        "camera0.label_image",
        "camera0.point_cloud",
        "camera0.X_WC",
    },
}


def joint_positions(station, context):
    return station.GetOutputPort("baxter.joint_state").Eval(context)[:7]


def test_station_exports_stable_port_names(baxter_station):
    inputs = {
        baxter_station.get_input_port(i).get_name() for i in range(baxter_station.num_input_ports())
    }
    outputs = {
        baxter_station.get_output_port(i).get_name()
        for i in range(baxter_station.num_output_ports())
    }
    assert inputs == EXPECTED_PORTS["inputs"]
    assert outputs == EXPECTED_PORTS["outputs"]
    for name in ["plant", "scene_graph", "driver", "gravity_compensation", "camera0"]:
        assert baxter_station.HasSubsystemNamed(name)


def test_arm_holds_the_neutral_pose_against_gravity(baxter_station, baxter_sim):
    simulator, context, _ = baxter_sim
    simulator.AdvanceTo(1.0)
    np.testing.assert_allclose(joint_positions(baxter_station, context), NEUTRAL, atol=2e-3)


@pytest.mark.parametrize("joint", [0, 3, 6])
def test_velocity_command_moves_the_commanded_joint_and_no_other(baxter_station, baxter_sim, joint):
    simulator, context, command = baxter_sim
    velocity = np.zeros(7)
    velocity[joint] = 0.5
    command.FixValue(context, velocity)
    simulator.AdvanceTo(0.4)
    command.FixValue(context, np.zeros(7))
    simulator.AdvanceTo(0.8)  # let the PD loop settle on the last target
    moved = joint_positions(baxter_station, context) - NEUTRAL
    assert moved[joint] == pytest.approx(0.5 * 0.4, abs=0.01)
    others = np.delete(moved, joint)
    assert np.max(np.abs(others)) < 5e-3


def test_joint_limits_hold_when_driven_past_them(baxter_station, baxter_sim):
    simulator, context, command = baxter_sim
    driver = baxter_station.GetSubsystemByName("driver")
    upper, lower = driver.joint_upper_limits, driver.joint_lower_limits
    command.FixValue(context, np.array([2.5, 2.5, 0, 2.5, 0, -5, 0]))
    worst_target, worst_measured = -np.inf, -np.inf
    for t in np.arange(0.1, 1.61, 0.1):
        simulator.AdvanceTo(t)
        target = baxter_station.GetOutputPort("baxter.commanded_position").Eval(context)
        measured = joint_positions(baxter_station, context)
        worst_target = max(worst_target, np.max(target - upper), np.max(lower - target))
        worst_measured = max(worst_measured, np.max(measured - upper), np.max(lower - measured))
    assert worst_target <= 1e-12
    assert worst_measured < 0.01  # PD overshoot only
    target = baxter_station.GetOutputPort("baxter.commanded_position").Eval(context)
    assert target[0] == pytest.approx(upper[0]) and target[1] == pytest.approx(upper[1])
    assert target[3] == pytest.approx(upper[3]) and target[5] == pytest.approx(lower[5])
    velocity = baxter_station.GetOutputPort("baxter.commanded_velocity").Eval(context)
    np.testing.assert_allclose(velocity, 0.0, atol=1e-12)  # pinned at the limits


def test_commands_are_clipped_to_the_velocity_limits(baxter_station, baxter_sim):
    simulator, context, command = baxter_sim
    command.FixValue(context, np.array([10.0, 0, 0, 0, 0, 0, -10.0]))
    simulator.AdvanceTo(0.1)
    velocity = baxter_station.GetOutputPort("baxter.commanded_velocity").Eval(context)
    np.testing.assert_allclose(velocity, [2.5, 0, 0, 0, 0, 0, -5.0])


def test_non_finite_command_holds_position(baxter_station, baxter_sim):
    simulator, context, command = baxter_sim
    command.FixValue(context, np.array([np.nan, np.inf, 0, 0, 0, 0, 0]))
    simulator.AdvanceTo(0.3)
    np.testing.assert_allclose(joint_positions(baxter_station, context), NEUTRAL, atol=2e-3)


def test_wrong_sized_command_is_a_clear_error(baxter_station):
    context = baxter_station.CreateDefaultContext()
    port = baxter_station.GetInputPort("baxter.velocity_command")
    with pytest.raises((RuntimeError, ValueError), match="size"):
        port.FixValue(context, np.zeros(3))
        Simulator(baxter_station, context).AdvanceTo(0.01)


def test_unconnected_command_holds_position(baxter_station):
    context = baxter_station.CreateDefaultContext()
    Simulator(baxter_station, context).AdvanceTo(0.3)
    np.testing.assert_allclose(joint_positions(baxter_station, context), NEUTRAL, atol=2e-3)


def test_driver_joint_order_is_the_arm_chain(baxter_station):
    plant = baxter_station.GetSubsystemByName("plant")
    context = baxter_station.CreateDefaultContext()
    state = baxter_station.GetOutputPort("baxter.joint_state").Eval(context)
    expected = [
        plant.GetJointByName(n).get_angle(plant.GetMyContextFromRoot(context))
        for n in BAXTER_RIGHT_ARM
    ]
    np.testing.assert_allclose(state[:7], expected)


def test_every_actuator_is_pd_controlled_with_the_scenario_gains(baxter_station):
    plant = baxter_station.GetSubsystemByName("plant")
    actuators = [plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices()]
    assert len(actuators) == 15 and all(a.has_controller() for a in actuators)
    gains = {a.joint().name(): a.get_controller_gains() for a in actuators}
    assert (gains["right_s1"].p, gains["right_s1"].d) == (3000.0, 150.0)
    assert (gains["right_w2"].p, gains["right_w2"].d) == (300.0, 20.0)


def test_a_camera_looking_at_a_point_has_it_on_its_optical_axis_and_its_image_upright():
    X = camera_looking_at([2.0, 1.0, 2.0], [0.0, 0.0, 1.0])
    aim_in_camera = X.inverse() @ np.array([0.0, 0.0, 1.0])
    np.testing.assert_allclose(aim_in_camera[:2], 0.0, atol=1e-12)  # straight ahead (+z)
    assert aim_in_camera[2] == pytest.approx(np.sqrt(6.0))  # its distance
    R = X.rotation().matrix()
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert R[2, 0] == pytest.approx(0.0)  # image x (right) is horizontal
    assert R[2, 1] < 0  # image y (down) points down in the world
    with pytest.raises(ValueError, match="straight up or down"):
        camera_looking_at([0.0, 0.0, 2.0], [0.0, 0.0, 1.0])
