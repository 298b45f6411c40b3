"""The cart-pole's data set for Dynamics-Nets (thesis 3.7): sequences under random
pushes around an LQR balance, rendered as depth images with per-body ground truth.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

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
from diagrams.sim.scenarios import load_scenario
from diagrams.sim.station import (
    add_plant,
    body_link_labels,
)


class CartPoleGenerator:
    """Cart-pole sequences (thesis 3.7.2): a random initial state (cart x in +-0.6 m, any
    pole angle, x' in +-1 m/s, pole rate in +-4 rad/s) and random forces, uniform in
    +-MAX_FORCE, each held 1-5 steps; or, for `upright_fraction` of them, a state near
    upright (normal about it, `upright_spread`), balanced by an LQR on the true model with
    noise on its force (`upright_forces='lqr'`) or left to fall under the random forces
    ('random'). The control of frame n is the force applied from frame n to n + 1 (N)."""

    def __init__(self, config: DatasetConfig):
        from diagrams.cartpole.scene import MAX_FORCE, make_cartpole_station, upright_state

        self.config = config
        self.max_force = MAX_FORCE
        self.upright = upright_state()
        scenario = load_scenario("cartpole")
        self.scenario = scenario
        builder = DiagramBuilder()
        plant, scene_graph = add_plant(builder, scenario)
        self.scene = RenderScene(builder, plant, scene_graph, scenario.cameras["camera0"])
        self.station = make_cartpole_station(scenario, cameras=False)
        self.context = self.station.CreateDefaultContext()
        self.plant = self.station.GetSubsystemByName("plant")
        self.plant_context = self.plant.GetMyMutableContextFromRoot(self.context)
        self.force = self.station.GetInputPort("force")
        self.force.FixValue(self.context, [0.0])
        self.lqr_gain = _upright_lqr_gain(scenario, self.upright)
        self.simulator = Simulator(self.station, self.context)

    def meta(self) -> DatasetMeta:
        plant = self.scene.plant
        labels = body_link_labels(plant, self.scenario.labelled_joints)
        return dataset_meta(
            self.config, "cartpole", self.scene.info, ["CartSlider", "PolePin"], ["force"],
            body_names(plant), labels,
        )  # fmt: skip

    def sequence(self, index: int) -> dict[str, np.ndarray]:
        from diagrams.cartpole.scene import DT, angle_from_upright

        rng = sequence_rng(self.config.seed, index)
        n = self.config.frames_per_sequence
        upright = rng.uniform() < self.config.upright_fraction
        balancing = upright and self.config.upright_forces == "lqr"
        if upright:
            x0 = self.upright + rng.normal(0, self.config.upright_spread)
        else:
            x0 = rng.uniform([-0.6, -np.pi, -1.0, -4.0], [0.6, np.pi, 1.0, 4.0])
        self.context.SetTime(0.0)
        self.plant.SetPositionsAndVelocities(self.plant_context, x0)
        self.simulator.Initialize()
        states, forces = [x0], []
        force, hold = 0.0, 0
        for t in range(n):
            x = states[-1]
            if balancing:
                error = x - self.upright
                error[1] = angle_from_upright(x[1])
                force = float(-(self.lqr_gain @ error)[0] + rng.normal(0, 0.1 * self.max_force))
            elif hold == 0:
                force, hold = rng.uniform(-self.max_force, self.max_force), int(rng.integers(1, 6))
            hold = max(hold - 1, 0)
            force = float(np.clip(force, -self.max_force, self.max_force))
            forces.append([force])
            if t + 1 == n:
                break
            self.force.FixValue(self.context, [force])
            self.simulator.AdvanceTo((t + 1) * DT)
            states.append(self.plant.GetPositionsAndVelocities(self.plant_context).copy())
        states = np.array(states)
        frames = [self.scene.render(x[:2]) for x in states]  # positions: cart x, pole angle
        return {
            "depth": np.array([depth_to_storage(f[0]) for f in frames]),
            "bodies": np.array([f[1] for f in frames]),
            "X_CB": np.array([f[2] for f in frames]),
            "joint_positions": states[:, :2],
            "joint_velocities": states[:, 2:],
            "commands": np.array(forces),
            "times": np.arange(n) * DT,
        }


def _upright_lqr_gain(scenario, upright: np.ndarray) -> np.ndarray:
    """K (1, 4) of u = -K (x - x_up), from continuous-time LQR on the cart-pole linearised
    at upright (a continuous copy of the plant: the discrete one has abstract state)."""
    from pydrake.multibody.parsing import ModelDirectives, ProcessModelDirectives
    from pydrake.multibody.plant import MultibodyPlant as Plant
    from pydrake.systems.controllers import LinearQuadraticRegulator

    from diagrams.sim.model_assets import make_parser

    plant = Plant(0.0)
    directives = ModelDirectives(directives=scenario.directives)
    ProcessModelDirectives(directives, plant, make_parser(plant))
    plant.Finalize()
    context = plant.CreateDefaultContext()
    plant.SetPositionsAndVelocities(context, upright)
    plant.get_actuation_input_port().FixValue(context, [0.0])
    regulator = LinearQuadraticRegulator(
        plant, context, np.diag([10.0, 100.0, 1.0, 1.0]), np.eye(1) * 0.01,
        input_port_index=plant.get_actuation_input_port().get_index(),
    )  # fmt: skip
    return -regulator.D()
