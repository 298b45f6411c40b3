"""Scenario loading and bad input: each error names the problem."""

import numpy as np
import pytest

from diagrams.sim.scenarios import ScenarioError, available_scenarios, load_scenario
from diagrams.sim.station import make_station


def test_shipped_scenarios_load():
    assert {"baxter", "sawyer_tabletop"} <= set(available_scenarios())
    for name in available_scenarios():
        scenario = load_scenario(name)
        assert scenario.name == name and scenario.directives and scenario.cameras


def test_unknown_scenario_names_the_available_ones():
    expected = r"unknown scenario 'baxterr'.*baxter, cartpole, sawyer_tabletop"
    with pytest.raises(ScenarioError, match=expected):
        load_scenario("baxterr")


def test_missing_file_is_named(tmp_path):
    with pytest.raises(ScenarioError, match="does not exist"):
        load_scenario(tmp_path / "nothing.yaml")


def test_malformed_yaml_names_the_file(tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text("driver: {joints: [a, b\ncameras: ]\n")
    with pytest.raises(ScenarioError, match="broken.yaml"):
        load_scenario(path)


def test_unknown_field_is_named(tmp_path):
    path = tmp_path / "typo.yaml"
    path.write_text("visual_varient: realistic\n")
    with pytest.raises(ScenarioError, match="visual_varient"):
        load_scenario(path)


def test_wrong_type_is_named(tmp_path):
    path = tmp_path / "wrong.yaml"
    path.write_text("driver:\n  control_period: fast\n")
    with pytest.raises(ScenarioError, match="control_period"):
        load_scenario(path)


@pytest.mark.parametrize(
    "text,message",
    [
        ("visual_variant: photoreal\n", "visual_variant"),
        ("mesh_decimation: 1.5\n", "mesh_decimation"),
        ("driver: {control_period: -1.0}\n", "control_period"),
        ("driver: {joints: [a, a]}\n", "repeats"),
        ("cameras:\n  camera0: {name: camera0, fps: 0.0}\n", r"cameras\.camera0\.fps"),
        ("cameras:\n  camera0: {name: camera0, fps: -30.0}\n", r"cameras\.camera0\.fps"),
    ],
)
def test_out_of_range_values_are_named(tmp_path, text, message):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ScenarioError, match=message):
        load_scenario(path)


def test_unknown_driver_joint_is_named():
    scenario = load_scenario("baxter")
    scenario.driver.joints = ["right_s0", "right_elbow"]
    with pytest.raises(ScenarioError, match="right_elbow"):
        make_station(scenario)


def test_gains_for_unknown_joint_are_named():
    scenario = load_scenario("baxter")
    scenario.gains["right_w9"] = scenario.default_gains
    with pytest.raises(ScenarioError, match="right_w9"):
        make_station(scenario)


def test_unknown_model_file_is_named():
    scenario = load_scenario("baxter")
    scenario.directives[2].add_model.file = "package://structdyn/baxter/nope.urdf"
    with pytest.raises(ScenarioError, match="nope.urdf"):
        make_station(scenario)


def test_sawyer_station_builds_with_gripper_and_cubes():
    station = make_station(load_scenario("sawyer_tabletop"))
    assert station.robot_name == "sawyer"
    context = station.CreateDefaultContext()
    plant = station.GetSubsystemByName("plant")
    plant_context = plant.GetMyContextFromRoot(context)
    fingers = [
        plant.GetJointByName(f"{s}_finger_joint").get_translation(plant_context)
        for s in ("left", "right")
    ]
    np.testing.assert_allclose(fingers, [0.0425, 0.0425])
    cube = plant.GetBodyByName("red_cube")
    assert plant.EvalBodyPoseInWorld(plant_context, cube).translation()[2] == pytest.approx(0.775)
    for camera in ("camera_left", "camera_right"):
        rgb = station.GetOutputPort(f"{camera}.rgb_image").Eval(context)
        assert (rgb.width(), rgb.height()) == (64, 64)
