"""The realistic visual variant: same kinematics as the primitive one, mesh visuals."""

import importlib.util

import numpy as np
import pytest
from pydrake.geometry import Mesh, Role
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import DiagramBuilder

import diagrams.sim.realistic_models as realistic
from diagrams.sim.scenarios import load_scenario
from diagrams.sim.station import add_plant


def plant_for(name: str, variant: str):
    scenario = load_scenario(name)
    scenario.visual_variant = variant
    builder = DiagramBuilder()
    plant, scene_graph = add_plant(builder, scenario)
    return plant, scene_graph


@pytest.mark.parametrize("name", ["baxter", "sawyer_tabletop"])
def test_both_variants_give_the_same_link_poses(name):
    (primitive, _), (meshes, _) = plant_for(name, "primitive"), plant_for(name, "realistic")
    assert primitive.num_positions() == meshes.num_positions()
    contexts = [primitive.CreateDefaultContext(), meshes.CreateDefaultContext()]
    rng = np.random.default_rng(1)
    for _ in range(3):
        q = primitive.GetPositions(contexts[0])
        lower, upper = primitive.GetPositionLowerLimits(), primitive.GetPositionUpperLimits()
        finite = np.isfinite(lower) & np.isfinite(upper)
        q[finite] = rng.uniform(lower[finite], upper[finite])
        for plant, context in zip((primitive, meshes), contexts, strict=True):
            plant.SetPositions(context, q)
        for i in range(primitive.num_bodies()):
            body = primitive.get_body(BodyIndex(i))
            twin = meshes.GetBodyByName(
                body.name(),
                meshes.GetModelInstanceByName(
                    primitive.GetModelInstanceName(body.model_instance())
                ),
            )
            X_a = primitive.EvalBodyPoseInWorld(contexts[0], body).GetAsMatrix4()
            X_b = meshes.EvalBodyPoseInWorld(contexts[1], twin).GetAsMatrix4()
            np.testing.assert_allclose(X_a, X_b, atol=1e-12)


def test_arm_links_see_meshes_and_collision_stays_primitive():
    plant, scene_graph = plant_for("baxter", "realistic")
    inspector = scene_graph.model_inspector()
    for link in ["right_upper_shoulder", "right_lower_elbow", "right_wrist", "torso"]:
        frame = plant.GetBodyFrameIdOrThrow(plant.GetBodyByName(link).index())
        perception = inspector.GetGeometries(frame, Role.kPerception)
        proximity = inspector.GetGeometries(frame, Role.kProximity)
        assert perception and all(isinstance(inspector.GetShape(g), Mesh) for g in perception)
        assert proximity and not any(isinstance(inspector.GetShape(g), Mesh) for g in proximity)
        # no collision-only shape got a visual role (the MJCF trap)
        assert not set(perception) & set(proximity)


@pytest.mark.slow
def test_decimation_removes_triangles_and_is_cached(tmp_path, monkeypatch):
    monkeypatch.setenv("STRUCTDYN_CACHE", str(tmp_path))
    package = realistic.realistic_package(0.5)
    mesh = package / "meshes" / "S0_S0_0.obj"
    source = realistic.robosuite_assets() / "robots/baxter/obj_meshes/upper_shoulder/S0/S0_0.obj"
    count = lambda path: sum(line.startswith("f ") for line in path.read_text().splitlines())  # noqa: E731
    kept, original = count(mesh), count(source)
    assert original > 2 * realistic.MIN_FACES_KEPT
    assert kept == pytest.approx(0.5 * original, rel=0.05)
    stamp = mesh.stat().st_mtime_ns
    assert realistic.realistic_package(0.5) == package  # second call: from the cache
    assert mesh.stat().st_mtime_ns == stamp
    assert (package / "LICENSE.robosuite").exists() and (package / "NOTICE").exists()


def test_missing_robosuite_is_a_clear_error(monkeypatch):
    monkeypatch.setattr(importlib.util, "find_spec", lambda name: None)
    with pytest.raises(realistic.MissingMeshesError, match="robosuite"):
        realistic.robosuite_assets()
