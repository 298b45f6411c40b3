"""Drake's cart-pole with an RGB-D camera (thesis 3.7): the dynamic scene of Dynamics-Nets.

State x = [cart position (m), pole angle (rad), cart velocity (m/s), pole rate (rad/s)];
the pole hangs down at angle 0 and stands up at pi (Drake's `PolePin` turns about -y).
The control is the horizontal force on the cart (N), saturated at `MAX_FORCE`.

`make_cartpole_station(scenario)` exports:
  force          in   force on the cart (N), saturated
  state          out  x (4)
  body_poses     out  every body's X_WB
  camera0.*      out  as `diagrams.sim.station` (rgb, depth, label, point cloud, X_WC)
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import (
    IllustrationProperties,
    Meshcat,
    PerceptionProperties,
    Rgba,
    Role,
    RoleAssign,
)
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Saturation

from diagrams.sim.scenarios import Scenario, load_scenario
from diagrams.sim.station import (
    add_link_labels,
    add_meshcat_visualization,
    add_plant,
    add_rgbd_camera,
)

MAX_FORCE = 100.0
"""Largest force on the cart (N)."""
DT = 0.02
"""The control step and the plant's time step (s), as the thesis."""
COLOURS = {"Cart": Rgba(0.15, 0.3, 0.85, 1.0), "Pole": Rgba(0.85, 0.15, 0.1, 1.0)}


def make_cartpole_station(
    scenario: Scenario | None = None, meshcat: Meshcat | None = None, cameras: bool = True
) -> Diagram:
    """The cart-pole station (see module doc); `cameras=False` leaves the camera out."""
    scenario = scenario or load_scenario("cartpole")
    builder = DiagramBuilder()
    plant, scene_graph = add_plant(builder, scenario)
    colour_bodies(plant, scene_graph, COLOURS)
    add_link_labels(plant, scene_graph, scenario.labelled_joints)
    if cameras:
        for name, camera in scenario.cameras.items():
            add_rgbd_camera(builder, plant, scene_graph, name, camera)
    saturation = builder.AddSystem(Saturation([-MAX_FORCE], [MAX_FORCE]))
    saturation.set_name("force_limit")
    builder.Connect(saturation.get_output_port(), plant.get_actuation_input_port())
    builder.ExportInput(saturation.get_input_port(), "force")
    builder.ExportOutput(plant.get_state_output_port(), "state")
    builder.ExportOutput(plant.get_body_poses_output_port(), "body_poses")
    if meshcat is not None:
        add_meshcat_visualization(
            builder, scene_graph, meshcat, list(scenario.cameras) if cameras else []
        )
    diagram = builder.Build()
    diagram.set_name("cartpole")
    return diagram


def colour_bodies(plant: MultibodyPlant, scene_graph, colours: dict[str, Rgba]) -> None:
    """Paints every illustration and perception geometry of the named bodies."""
    inspector = scene_graph.model_inspector()
    source = plant.get_source_id()
    for body_name, rgba in colours.items():
        frame = plant.GetBodyFrameIdOrThrow(plant.GetBodyByName(body_name).index())
        for geometry in inspector.GetGeometries(frame, Role.kPerception):
            props = PerceptionProperties(inspector.GetPerceptionProperties(geometry))
            props.UpdateProperty("phong", "diffuse", rgba)
            scene_graph.RemoveRole(source, geometry, Role.kPerception)
            scene_graph.AssignRole(source, geometry, props, RoleAssign.kNew)
        for geometry in inspector.GetGeometries(frame, Role.kIllustration):
            props = IllustrationProperties(inspector.GetIllustrationProperties(geometry))
            props.UpdateProperty("phong", "diffuse", rgba)
            scene_graph.RemoveRole(source, geometry, Role.kIllustration)
            scene_graph.AssignRole(source, geometry, props, RoleAssign.kNew)


def upright_state(cart: float = 0.0) -> np.ndarray:
    """The balanced state: pole up, at rest, cart at `cart` (m)."""
    return np.array([cart, np.pi, 0.0, 0.0])


def angle_from_upright(theta):
    """The pole angle θ (rad, 0 hanging) as its signed offset from upright, in [-π, π)."""
    return theta % (2 * np.pi) - np.pi
