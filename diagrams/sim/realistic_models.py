"""The realistic visual variant: our URDFs with robosuite's meshes, decimated, as visuals.

robosuite==1.5.2 (MIT; Sawyer meshes Apache-2.0, Baxter meshes BSD, see models/NOTICE)
ships OBJ meshes and MJCF models of both robots. Its MJCF body frames coincide with the
URDF link frames, so each mesh geom's pose relative to a common anchor body (`torso` for
Baxter, `base` for Sawyer) places it exactly on our link. The kinematics, inertias and
collision shapes stay those of `models/`; only the `<visual>` elements change, so both
variants give the same link poses.

Derived files go to `cache_dir()/realistic-<key>/`, a package named
`structdyn_realistic`, keyed by the generator version, robosuite's version, the decimation
and the primitive URDFs' contents. They are built once, atomically (a temporary folder
renamed into place), so parallel processes may race safely.
"""

from __future__ import annotations

import dataclasses as dc
import hashlib
import importlib.metadata
import importlib.util
import os
import shutil
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import BodyIndex
from tqdm import tqdm

from diagrams.sim.model_assets import MODELS_DIR, REALISTIC_PACKAGE, cache_dir, make_parser

GENERATOR_VERSION = 2
ROBOSUITE_VERSION = "1.5.2"
MIN_FACES_KEPT = 1000
"""No mesh is decimated below this many triangles (robosuite's Sawyer parts are small)."""


@dc.dataclass(frozen=True)
class MeshVisual:
    """One mesh visual of a link: its pose in the link frame, source file and colour."""

    link: str
    X_LG: RigidTransform
    source: Path
    scale: np.ndarray
    rgba: tuple[float, float, float, float]


@dc.dataclass(frozen=True)
class RobotMeshes:
    """Where a robot's meshes come from: its URDF (relative to models/), the robosuite
    MJCF (relative to robosuite's assets) and the body both descriptions share as anchor."""

    urdf: str
    mjcf: str
    anchor: str


ROBOTS = (
    RobotMeshes("baxter/baxter.urdf", "robots/baxter/robot.xml", "torso"),
    RobotMeshes("sawyer/sawyer.urdf", "robots/sawyer/robot.xml", "base"),
)
GRIPPER_URDF = "robotiq_2f85/robotiq_2f85.urdf"
GRIPPER_BASE_MESH = "grippers/meshes/robotiq_85_gripper/robotiq_arg2f_base_link.obj"


class MissingMeshesError(RuntimeError):
    """robosuite (the source of the meshes) is not installed."""


def robosuite_assets() -> Path:
    """robosuite's `models/assets` folder, found without importing robosuite (its
    `__init__` imports mujoco, which structdyn does not install)."""
    spec = importlib.util.find_spec("robosuite")
    if spec is None or spec.origin is None:
        raise MissingMeshesError(
            "the realistic visual variant needs robosuite's meshes: "
            f"pip install --no-deps robosuite=={ROBOSUITE_VERSION} (make does this)"
        )
    return Path(spec.origin).parent / "models" / "assets"


def realistic_package(decimation: float = 0.9) -> Path:
    """The folder of the `structdyn_realistic` package for this decimation (the fraction
    of triangles removed), built on first use."""
    assets = robosuite_assets()
    key = _cache_key(decimation)
    target = cache_dir() / f"realistic-{key}"
    if (target / "package.xml").exists():
        return target
    target.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".realistic-{key}-", dir=target.parent))
    try:
        _build_package(staging, assets, decimation)
        try:
            os.replace(staging, target)
        except OSError:  # another process finished first
            if not (target / "package.xml").exists():
                raise
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return target


def _cache_key(decimation: float) -> str:
    digest = hashlib.sha256()
    digest.update(f"{GENERATOR_VERSION}:{_robosuite_version()}:{decimation:.4f}".encode())
    for relative in [r.urdf for r in ROBOTS] + [GRIPPER_URDF]:
        digest.update((MODELS_DIR / relative).read_bytes())
    return digest.hexdigest()[:16]


def _robosuite_version() -> str:
    try:
        return importlib.metadata.version("robosuite")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def _build_package(out: Path, assets: Path, decimation: float) -> None:
    visuals: dict[str, list[MeshVisual]] = {}
    for robot in ROBOTS:
        visuals[robot.urdf] = mjcf_mesh_visuals(robot, assets)
    visuals[GRIPPER_URDF] = [
        MeshVisual(
            "robotiq_base",
            RigidTransform(),
            assets / GRIPPER_BASE_MESH,
            np.ones(3),
            (0.1, 0.1, 0.1, 1.0),
        )
    ]
    sources = sorted({(v.source, tuple(v.scale)) for vs in visuals.values() for v in vs})
    mesh_names: dict[tuple, str] = {}
    (out / "meshes").mkdir(parents=True)
    for source, scale in tqdm(sources, desc="decimating robosuite meshes", unit="mesh"):
        name = f"{source.parent.name}_{source.stem}.obj"
        decimate_mesh(source, np.array(scale), decimation, out / "meshes" / name)
        mesh_names[(source, scale)] = name
    for urdf, link_visuals in visuals.items():
        write_realistic_urdf(
            MODELS_DIR / urdf, out / urdf, link_visuals, mesh_names, Path(urdf).parent
        )
    licence = assets.parent.parent.parent / f"robosuite-{_robosuite_version()}.dist-info"
    for notice in [MODELS_DIR / "NOTICE", licence / "licenses" / "LICENSE"]:
        if notice.exists():
            shutil.copy(
                notice, out / f"{notice.name}{'.robosuite' if notice.name == 'LICENSE' else ''}"
            )
    (out / "package.xml").write_text(
        '<?xml version="1.0"?>\n<package format="2">\n'
        f"  <name>{REALISTIC_PACKAGE}</name>\n  <version>0.1.0</version>\n"
        "  <description>structdyn models with decimated robosuite meshes</description>\n"
        '  <maintainer email="structdyn@example.invalid">structdyn</maintainer>\n'
        "  <license>MIT AND Apache-2.0 AND BSD-3-Clause</license>\n</package>\n"
    )


def mjcf_mesh_visuals(robot: RobotMeshes, assets: Path) -> list[MeshVisual]:
    """The mesh visuals of robosuite's MJCF, each attached to the URDF link of the same
    name as its body (or of its nearest ancestor with one), posed via the anchor body."""
    mjcf_path = assets / robot.mjcf
    root = ET.parse(mjcf_path).getroot()
    meshes = {
        m.get("name"): (mjcf_path.parent / m.get("file"), _floats(m.get("scale"), np.ones(3)))
        for m in root.iter("mesh")
    }
    materials = {m.get("name"): _floats(m.get("rgba"), None) for m in root.iter("material")}
    defaults = {
        d.get("class"): (d.find("geom").attrib if d.find("geom") is not None else {})
        for d in root.iter("default")
        if d.get("class")
    }
    X_AL = _urdf_link_poses(MODELS_DIR / robot.urdf, robot.anchor)
    anchor = next(b for b in root.iter("body") if b.get("name") == robot.anchor)
    visuals: list[MeshVisual] = []

    def walk(body: ET.Element, X_AB: RigidTransform, link: str | None) -> None:
        link = body.get("name") if body.get("name") in X_AL else link
        for geom in body.findall("geom"):
            attrs = {**defaults.get(geom.get("class"), {}), **geom.attrib}
            is_visual = attrs.get("contype") == "0" and attrs.get("conaffinity") == "0"
            if attrs.get("type") != "mesh" or not is_visual or link is None:
                continue
            source, scale = meshes[attrs["mesh"]]
            rgba = materials.get(attrs.get("material")) if attrs.get("material") else None
            if rgba is None:
                rgba = _floats(attrs.get("rgba"), np.array([0.5, 0.5, 0.5, 1.0]))
            X_LG = X_AL[link].inverse() @ X_AB @ _mjcf_pose(geom)
            visuals.append(MeshVisual(link, X_LG, source, scale, tuple(float(c) for c in rgba)))
        for child in body.findall("body"):
            walk(child, X_AB @ _mjcf_pose(child), link)

    walk(anchor, RigidTransform(), robot.anchor)
    return visuals


def _floats(text: str | None, default):
    return default if text is None else np.array([float(x) for x in text.split()])


def _mjcf_pose(element: ET.Element) -> RigidTransform:
    """An MJCF body or geom pose (pos, and quat [w x y z] or euler with compiler
    angle="radian" and MuJoCo's default intrinsic xyz sequence)."""
    position = _floats(element.get("pos"), np.zeros(3))
    if element.get("quat") is not None:
        w, x, y, z = _floats(element.get("quat"), None)
        rotation = RotationMatrix(Quaternion(w, x, y, z) if w or x or y or z else Quaternion())
    elif element.get("euler") is not None:
        a, b, c = _floats(element.get("euler"), None)
        rotation = RotationMatrix.MakeXRotation(a) @ RotationMatrix.MakeYRotation(b)
        rotation = rotation @ RotationMatrix.MakeZRotation(c)
    else:
        rotation = RotationMatrix()
    return RigidTransform(rotation, position)


def _urdf_link_poses(urdf: Path, anchor: str) -> dict[str, RigidTransform]:
    """X_AL of every link of the URDF at zero joint positions, A = the anchor link."""
    plant = MultibodyPlant(0.0)
    make_parser(plant).AddModels(str(urdf))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(anchor))
    plant.Finalize()
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, np.zeros(plant.num_positions()))
    poses = {}
    for i in range(plant.num_bodies()):
        body = plant.get_body(BodyIndex(i))
        if body.name() != "world":
            poses[body.name()] = plant.EvalBodyPoseInWorld(context, body)
    return poses


def decimate_mesh(source: Path, scale: np.ndarray, decimation: float, target: Path) -> int:
    """Loads a mesh (OBJ or STL, all parts merged, coincident vertices welded whatever
    their normals and texture coordinates), scales it, removes `decimation` of its
    triangles (keeping at least MIN_FACES_KEPT) with fast-simplification's quadric
    decimation and writes an OBJ without materials; returns the triangle count written."""
    import trimesh

    mesh = trimesh.load(source, force="mesh", process=True)
    mesh.merge_vertices(merge_tex=True, merge_norm=True)
    mesh.apply_scale(scale)
    target_faces = max(round(len(mesh.faces) * (1.0 - decimation)), MIN_FACES_KEPT)
    if target_faces < len(mesh.faces):
        mesh = mesh.simplify_quadric_decimation(face_count=target_faces)
    mesh.visual = trimesh.visual.ColorVisuals(mesh)
    target.write_text(
        trimesh.exchange.obj.export_obj(
            mesh, include_normals=True, include_color=False, include_texture=False
        )
    )
    return len(mesh.faces)


def write_realistic_urdf(
    source: Path,
    target: Path,
    visuals: list[MeshVisual],
    mesh_names: dict[tuple, str],
    package_subdir: Path,
) -> None:
    """Copies `source` with the <visual> elements of every link that has mesh visuals
    replaced by them (mesh paths relative to the written URDF)."""
    ET.register_namespace("drake", "http://drake.mit.edu")
    tree = ET.parse(source)
    by_link: dict[str, list[MeshVisual]] = {}
    for visual in visuals:
        by_link.setdefault(visual.link, []).append(visual)
    depth = "../" * len(package_subdir.parts)
    for link in tree.getroot().iter("link"):
        mine = by_link.get(link.get("name"))
        if not mine:
            continue
        for old in link.findall("visual"):
            link.remove(old)
        for k, visual in enumerate(mine):
            element = ET.SubElement(link, "visual", name=f"{link.get('name')}_mesh_{k}")
            xyz = " ".join(f"{v:.9g}" for v in visual.X_LG.translation())
            rpy = " ".join(f"{v:.9g}" for v in RollPitchYaw(visual.X_LG.rotation()).vector())
            ET.SubElement(element, "origin", xyz=xyz, rpy=rpy)
            geometry = ET.SubElement(element, "geometry")
            name = mesh_names[(visual.source, tuple(visual.scale))]
            ET.SubElement(geometry, "mesh", filename=f"{depth}meshes/{name}")
            material = ET.SubElement(element, "material", name=f"{link.get('name')}_mat_{k}")
            ET.SubElement(material, "color", rgba=" ".join(f"{c:.6g}" for c in visual.rgba))
    target.parent.mkdir(parents=True, exist_ok=True)
    tree.write(target, xml_declaration=True, encoding="utf-8")
