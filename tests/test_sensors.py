"""Camera outputs: depth sees the arm, labels name links, the cloud matches the intrinsics."""

import numpy as np
import pytest
from pydrake.geometry import (
    MakeRenderEngineVtk,
    RenderEngineVtkParams,
    Sphere,
)
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, CoulombFriction
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import CameraConfig, CameraInfo, ImageDepth32F

from diagrams.sim.scenarios import load_scenario
from diagrams.sim.sensors import DepthNoise, depth_to_organized_cloud, pixel_rays, subsampled_camera
from diagrams.sim.station import add_rgbd_camera, camera_info, link_label_table, make_station


@pytest.fixture(scope="module")
def baxter_images(baxter_station):
    context = baxter_station.CreateDefaultContext()

    def read(name):
        return np.array(
            baxter_station.GetOutputPort(f"camera0.{name}").Eval(context).data
        ).squeeze()

    return {
        "context": context,
        "depth": read("depth_image"),
        "label": read("label_image"),
        "cloud": baxter_station.GetOutputPort("camera0.point_cloud").Eval(context),
        "X_WC": baxter_station.GetOutputPort("camera0.X_WC").Eval(context),
    }


def test_camera_has_the_thesis_intrinsics():
    info = camera_info(load_scenario("baxter").cameras["camera0"])
    assert (info.width(), info.height()) == (320, 240)
    assert info.focal_x() == pytest.approx(294.68) and info.focal_y() == pytest.approx(294.68)
    assert info.center_x() == pytest.approx(160.25) and info.center_y() == pytest.approx(120.25)


def test_depth_and_labels_see_every_arm_link(baxter_images):
    label, depth = baxter_images["label"], baxter_images["depth"]
    assert label.shape == depth.shape == (240, 320)
    assert set(np.unique(label)) == set(range(8))
    assert (label > 0).mean() > 0.15  # the arm fills a good share of the image
    assert np.all(np.isfinite(depth[label > 0])) and np.all(depth[label > 0] > 0.3)


def test_label_table_follows_the_chain(baxter_station):
    plant = baxter_station.GetSubsystemByName("plant")
    table = link_label_table(plant, load_scenario("baxter").labelled_joints)
    assert table[1] == ["baxter::right_upper_shoulder"]
    assert table[4] == ["baxter::right_lower_elbow"]
    assert set(table[7]) == {"baxter::right_wrist", "baxter::right_hand", "baxter::right_gripper"}
    assert "baxter::torso" in table[0] and "baxter::left_wrist" in table[0]
    assert "floor::floor" in table[0]


def test_point_cloud_matches_depth_and_intrinsics(baxter_images):
    cloud, depth = baxter_images["cloud"], baxter_images["depth"]
    info = camera_info(load_scenario("baxter").cameras["camera0"])
    assert cloud.shape == (3, 240, 320) and cloud.dtype == np.float32
    valid = np.isfinite(depth) & (depth > 0)
    assert valid.mean() > 0.3
    np.testing.assert_array_equal(cloud[2][valid], depth[valid])
    np.testing.assert_array_equal(cloud[:, ~valid], 0.0)
    v, u = np.nonzero(valid)
    x_expected = (u + 0.5 - info.center_x()) / info.focal_x() * depth[v, u]
    y_expected = (v + 0.5 - info.center_y()) / info.focal_y() * depth[v, u]
    np.testing.assert_allclose(cloud[0][v, u], x_expected, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(cloud[1][v, u], y_expected, rtol=1e-6, atol=1e-7)


def test_depth_to_cloud_on_hand_made_values():
    info = CameraInfo(4, 2, 2.0, 4.0, 2.0, 1.0)  # w, h, fx, fy, cx, cy
    depth = np.array([[1.0, 2.0, np.inf, 0.0], [np.nan, 4.0, 1.0, 1.0]], np.float32)
    cloud = depth_to_organized_cloud(depth, info)
    # pixel (row 0, col 1): x = (1.5 - 2) / 2 * 2 = -0.5, y = (0.5 - 1) / 4 * 2 = -0.25
    np.testing.assert_allclose(cloud[:, 0, 1], [-0.5, -0.25, 2.0])
    # pixel (row 1, col 3): x = (3.5 - 2) / 2 = 0.75, y = (1.5 - 1) / 4 = 0.125
    np.testing.assert_allclose(cloud[:, 1, 3], [0.75, 0.125, 1.0])
    for row, col in [(0, 2), (0, 3), (1, 0)]:
        np.testing.assert_array_equal(cloud[:, row, col], 0.0)


def test_labelled_points_lie_on_their_links_geometry(baxter_station, baxter_images):
    """Back-project each labelled pixel to the world and find the nearest collision
    geometry (the primitive variant's collision shapes are its visual shapes)."""
    plant = baxter_station.GetSubsystemByName("plant")
    query = baxter_station.GetOutputPort("query_object").Eval(baxter_images["context"])
    inspector = query.inspector()
    table = link_label_table(plant, load_scenario("baxter").labelled_joints)
    label_of_body = {name: k for k, names in table.items() for name in names}
    label, cloud, X_WC = baxter_images["label"], baxter_images["cloud"], baxter_images["X_WC"]
    rows, cols = np.nonzero(label > 0)
    pick = np.random.default_rng(0).choice(len(rows), 1500, replace=False)
    distances, agree = [], 0
    for i in pick:
        r, c = rows[i], cols[i]
        p_W = X_WC @ cloud[:, r, c].astype(float)
        results = query.ComputeSignedDistanceToPoint(p_W, threshold=0.05)
        nearest = min(results, key=lambda d: abs(d.distance))
        body = plant.GetBodyFromFrameId(inspector.GetFrameId(nearest.id_G))
        distances.append(abs(nearest.distance))
        agree += label_of_body[body.scoped_name().get_full()] == label[r, c]
    distances = np.array(distances)
    assert np.percentile(distances, 99) < 2e-3  # metres
    assert agree / len(pick) > 0.98


def test_pixel_centres_follow_the_renderer():
    """A sphere rendered with off-centre intrinsics: its depth mask must equal the pixels
    whose centre ray (pixel_rays) hits the sphere, so clouds and images agree exactly."""
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, 0.0)
    radius, centre = 0.2, np.array([0.07, -0.05, 1.5])
    plant.RegisterVisualGeometry(
        plant.world_body(), RigidTransform(centre), Sphere(radius), "ball", [1, 0, 0, 1]
    )
    plant.RegisterCollisionGeometry(
        plant.world_body(), RigidTransform(centre), Sphere(radius), "ball", CoulombFriction()
    )
    plant.Finalize()
    scene_graph.AddRenderer("vtk", MakeRenderEngineVtk(RenderEngineVtkParams()))
    config = CameraConfig(width=80, height=60, center_x=37.3, center_y=31.6, label=True)
    config.focal = CameraConfig.FocalLength(x=120.0, y=110.0)
    config.renderer_name = "vtk"
    add_rgbd_camera(builder, plant, scene_graph, "cam", config)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    depth = diagram.GetOutputPort("cam.depth_image").Eval(context).data.squeeze()
    rays = pixel_rays(camera_info(config))
    directions = np.stack([rays[0], rays[1], np.ones_like(rays[0])])
    directions /= np.linalg.norm(directions, axis=0)
    along = np.einsum("kij,k->ij", directions, centre)
    miss_distance = np.sqrt(np.maximum(centre @ centre - along**2, 0))
    expected = miss_distance < radius
    rendered = np.isfinite(depth)
    assert expected.sum() > 600
    assert (expected != rendered).sum() <= 0.02 * expected.sum()


def test_a_subsampled_camera_renders_the_subsampled_cloud(baxter_images):
    """Every pixel of the camera at stride 2 sees the ray of the full camera's pixel it
    replaces (exactly), so its rendered cloud is the full one subsampled, edge pixels aside."""
    scenario = load_scenario("baxter")
    full = scenario.cameras["camera0"]
    small = subsampled_camera(full, 2)
    assert (small.width, small.height) == (full.width // 2, full.height // 2)
    np.testing.assert_allclose(
        pixel_rays(camera_info(small)), pixel_rays(camera_info(full))[:, ::2, ::2], atol=1e-12
    )
    scenario.cameras["camera0"] = small
    station = make_station(scenario)
    cloud = station.GetOutputPort("camera0.point_cloud").Eval(station.CreateDefaultContext())
    expected = baxter_images["cloud"][:, ::2, ::2]
    assert cloud.shape == expected.shape
    differs = np.abs(cloud - expected).max(axis=0) > 1e-3  # m
    assert (expected[2] > 0).mean() > 0.5
    assert differs.mean() < 0.005
    for stride in (0, 3):
        with pytest.raises(ValueError, match="does not divide"):
            subsampled_camera(full, stride)


def test_depth_noise_has_the_thesis_statistics_and_keeps_invalid_pixels():
    depth = ImageDepth32F(200, 100)
    depth.mutable_data[:] = 2.0
    depth.mutable_data[:10] = 0.0  # too near
    depth.mutable_data[10:20] = np.inf  # no return
    system = DepthNoise(200, 100, "scaled", seed=1)
    context = system.CreateDefaultContext()
    system.get_input_port().FixValue(context, depth)
    noisy = np.array(system.get_output_port().Eval(context).data[..., 0])
    assert np.all(noisy[:10] == 0.0) and np.all(noisy[10:20] == np.inf)
    error = noisy[20:] - 2.0
    assert abs(error.mean()) < 5e-4
    assert error.std() == pytest.approx(0.0075 * 2.0, rel=0.03)  # σ = 0.75 cm per metre
    again = np.array(system.get_output_port().Eval(context).data[..., 0])
    np.testing.assert_array_equal(noisy, again)  # the same time, the same noise
    context.SetTime(1 / 30)
    later = np.array(system.get_output_port().Eval(context).data[..., 0])
    assert not np.array_equal(noisy, later)
    with pytest.raises(ValueError, match="depth noise"):
        DepthNoise(2, 2, "loud")
