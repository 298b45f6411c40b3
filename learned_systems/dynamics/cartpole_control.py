"""MPPI on the cart-pole (thesis 3.7, Table 3.3): the controller as a Drake system, the
ground-truth rollout models (Drake's own plant, one sample after another, and its exact
step batched in torch), and the closed loop with logging.

The task: swing the pole up from hanging and balance it with the cart near the centre.
Every model is judged by the same cost on the true state (`CartPoleCost`), averaged over
the run, and by whether the pole is balanced at the end (`BALANCE_DEG` for the last
`BALANCE_SECONDS`, cart inside the rail `RAIL`).
"""

from __future__ import annotations

import dataclasses as dc
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem

from diagrams.cartpole.scene import DT, MAX_FORCE, angle_from_upright, make_cartpole_station
from diagrams.logs.encoders import NUMBERS
from diagrams.logs.mcap_file import McapFile
from diagrams.logs.mcap_logging import McapLogger, git_commit, json_stream
from learned_systems.common.devices import module_device
from learned_systems.dynamics.mppi import MPPI, MPPIConfig, batched_rollout
from learned_systems.flow.networks import for_inference

BALANCE_DEG = 12.0
BALANCE_SECONDS = 2.0
RAIL = 0.8
"""|cart position| (m) a run must stay inside (the camera sees x in +-0.93 m at the rail,
the whole cart for |x| < 0.68 m; the training data start within +-0.6 m)."""
THESIS_TABLE_3_3 = {
    "ground_truth": "50 x 20, loss -0.58, 4 Hz",
    "exact": "(not in the thesis)",
    "linear": "20000 x 8, 0.37, 36 Hz",
    "recurrent": "20000 x 8, 0.43, 11 Hz",
}
"""Thesis Table 3.3 by model: MPPI's rollouts x length, the loss and the control rate."""
MPPI_PRESETS: dict[str, MPPIConfig] = {}
"""The cart-pole's MPPI settings: "ground_truth" (the thesis's, on the Drake plant),
"learned" (on a Dynamics-Net), "exact" (on the batched exact model), read through
`learned_systems.common.presets.preset`."""
MPPI_PRESETS["ground_truth"] = MPPIConfig(
    samples=50, horizon=30, temperature=0.3, noise_sigma=0.6 * MAX_FORCE,
    control_min=-MAX_FORCE, control_max=MAX_FORCE,
)  # fmt: skip
"""The thesis ran 50 x 20 rollouts of the simulator; at 20 steps (0.4 s) our Drake
cart-pole (10 kg cart) swung but did not balance in 300 steps, at 30 it balanced."""


@dc.dataclass
class CartPoleCost:
    """Running cost on the true state x = [x, theta, xdot, thetadot] and force u (N):
    upright (1 + cos theta) + cart x^2 + cart_rate xdot^2 + pole_rate thetadot^2
    + force (u / MAX_FORCE)^2. 0 when balanced at the centre; 2 x upright hanging."""

    upright: float = 2.0
    cart: float = 1.0
    cart_rate: float = 0.02
    pole_rate: float = 0.01
    force: float = 0.001

    def __call__(self, states: torch.Tensor, forces: torch.Tensor) -> torch.Tensor:
        x, theta, xdot, thetadot = states.unbind(-1)
        return (
            self.upright * (1 + torch.cos(theta))
            + self.cart * x**2
            + self.cart_rate * xdot**2
            + self.pole_rate * thetadot**2
            + self.force * (forces[..., 0] / MAX_FORCE) ** 2
        )


class SimulatorRollouts:
    """The ground-truth rollout model: each sampled control sequence is simulated on
    Drake's cart-pole plant (no camera), one sample after another."""

    def __init__(self, cost: CartPoleCost):
        self.cost = cost
        self.station = make_cartpole_station(cameras=False)
        self.context = self.station.CreateDefaultContext()
        self.plant = self.station.GetSubsystemByName("plant")
        self._plant_context = self.plant.GetMyMutableContextFromRoot(self.context)
        self._force = self.station.GetInputPort("force")
        self._simulator = Simulator(self.station, self.context)
        self._simulator.Initialize()

    def __call__(self, state: torch.Tensor, controls: torch.Tensor) -> torch.Tensor:
        samples, horizon, _ = controls.shape
        u = controls.cpu().numpy().astype(float)
        visited = np.zeros((samples, horizon, 4))
        for k in range(samples):
            self.plant.SetPositionsAndVelocities(self._plant_context, state.cpu().numpy())
            for t in range(horizon):
                self._force.FixValue(self.context, u[k, t])
                self._simulator.AdvanceTo(self.context.get_time() + DT)
                visited[k, t] = self.plant.GetPositionsAndVelocities(self._plant_context)
        costs = self.cost(torch.from_numpy(visited), torch.from_numpy(u))
        return costs.sum(-1).float()


class ExactCartPole:
    """The cart-pole plant's discrete step, batched in torch: states (N, 4) = (x, θ, ẋ, θ̇)
    and forces (N, 1) in N to the next states, for a cart of mass M with a point-mass pole
    (m at l from the pin, no damping; θ = 0 hangs), read from the plant:

        d = M + m sin²θ;  ẍ = (F + m sinθ (l θ̇² + g cosθ)) / d
        θ̈ = −(F cosθ + m l θ̇² sinθ cosθ + (M + m) g sinθ) / (l d)
        v' = v + DT a;  q' = q + DT v'

    the plant's own semi-implicit Euler step of DT (for this contact-free plant its SAP
    step reduces to it: a test checks the two agree to 1e-9 over 30 random steps). The
    forces are not saturated here (MPPI's samples are clipped to the bounds already)."""

    def __init__(self):
        plant = make_cartpole_station(cameras=False).GetSubsystemByName("plant")
        self.cart_mass = plant.GetBodyByName("Cart").default_mass()
        self.pole_mass = plant.GetBodyByName("Pole").default_mass()
        pin = plant.GetJointByName("PolePin").frame_on_child().GetFixedPoseInBodyFrame()
        self.pole_length = float(np.linalg.norm(pin.translation()))
        self.gravity = float(-plant.gravity_field().gravity_vector()[2])

    def __call__(self, states: torch.Tensor, forces: torch.Tensor) -> torch.Tensor:
        M, m, g = self.cart_mass, self.pole_mass, self.gravity
        length = self.pole_length
        x, theta, xdot, thetadot = states.unbind(-1)
        force = forces[..., 0]
        sin, cos = torch.sin(theta), torch.cos(theta)
        d = M + m * sin**2
        xddot = (force + m * sin * (length * thetadot**2 + g * cos)) / d
        thetaddot = -(force * cos + m * length * thetadot**2 * sin * cos + (M + m) * g * sin) / (
            length * d
        )
        xdot, thetadot = xdot + DT * xddot, thetadot + DT * thetaddot
        return torch.stack([x + DT * xdot, theta + DT * thetadot, xdot, thetadot], dim=-1)


class MPPIController(LeafSystem):
    """MPPI as a system: input `state` (n: the true state, or a learned model's state),
    output `force` (1, N), a new command every DT. The nominal control sequence lives in
    `mppi` (one context at a time: `mppi.reset()` starts a new run). `compute_times`
    collects the seconds each command took."""

    def __init__(self, mppi: MPPI, state_size: int):
        super().__init__()
        self.mppi = mppi
        self.compute_times: list[float] = []
        self._state = self.DeclareVectorInputPort("state", state_size)
        self._force = self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(DT, 0.0, self._update)
        self.DeclareStateOutputPort("force", self._force)

    def _update(self, context, discrete_state):
        start = time.perf_counter()
        state = torch.as_tensor(np.array(self._state.Eval(context)), dtype=torch.float32)
        force = self.mppi.command(state)
        self.compute_times.append(time.perf_counter() - start)
        discrete_state.set_value(self._force, force.cpu().numpy().astype(float))


class PoseStateEstimator(LeafSystem):
    """A Dynamics-Net's state from the camera: encodes the current point cloud into the
    pose vector and updates the transition's state with it (`observe`: the finite-
    differenced rate for the Linear model, the GRU's memory for the Recurrent one).

    `rate_gain` g in (0, 1] low-passes the finite-differenced pose rate d_t:
    v_t = (1 − g) v_{t−1} + g d_t (1: the raw difference). Differencing the encoder's
    frame-to-frame errors makes the rate noisy, and ground-truth MPPI fed the true state
    with 0.8° of angle noise, differenced, fails to balance where it balances with
    g = 0.3 (docs/results/cartpole.md).

    `memory` False starts each frame's state afresh from the last two poses
    (`initial_state`: the Recurrent model's GRU memory zero, as its training rollouts
    start; the Linear model's state is that already) instead of `observe`.

    The output is the state at the current frame (direct feedthrough from the cloud, so
    a controller updating at the same time acts on this frame, as the ground-truth one
    acts on the true state); every DT it is kept as the previous state for the next.

    It runs a copy of the model made for inference (`networks.for_inference`), on the
    model's device.

    Ports: inputs point_cloud (3, H, W), force (1, the control applied since the last
    frame); output state (the transition's state)."""

    def __init__(self, model, shape: tuple[int, int], rate_gain: float = 1.0, memory: bool = True):
        super().__init__()
        if not 0 < rate_gain <= 1:
            raise ValueError(f"rate_gain must be in (0, 1], not {rate_gain}")
        self.memory = memory
        self.device = module_device(model)
        self.model = for_inference(model, self.device)
        self.rate_gain = rate_gain
        self._scale = model.config.control_scale
        self._cloud = self.DeclareAbstractInputPort(
            "point_cloud", AbstractValue.Make(np.zeros((3, *shape), np.float32))
        )
        self._force = self.DeclareVectorInputPort("force", 1)
        size = model.transition.state_dim
        self._previous = self.DeclareDiscreteState(size)
        self._started = self.DeclareDiscreteState(1)
        self._output = self.DeclareVectorOutputPort(
            "state",
            size,
            self._calc_state,
            prerequisites_of_calc={
                self.input_port_ticket(self._cloud.get_index()),
                self.input_port_ticket(self._force.get_index()),
                self.discrete_state_ticket(self._previous),
                self.discrete_state_ticket(self._started),
            },
        )
        self.DeclarePeriodicDiscreteUpdateEvent(DT, 0.0, self._update)

    @torch.no_grad()
    def _calc_state(self, context, output):
        cloud = torch.from_numpy(np.asarray(self._cloud.Eval(context), np.float32))[None]
        pose, _ = self.model.encode(cloud.to(self.device))
        transition = self.model.transition
        if context.get_discrete_state(self._started).value()[0] == 0:
            state = transition.initial_state(pose, pose)  # at rest until a second frame
        else:
            previous = torch.from_numpy(
                np.array(context.get_discrete_state(self._previous).value(), np.float32)
            )[None].to(self.device)
            force = torch.tensor(
                [[self._force.Eval(context)[0] * self._scale]],
                dtype=torch.float32,
                device=self.device,
            )
            if self.memory:
                state = transition.observe(previous, force, pose)
            else:
                state = transition.initial_state(previous[:, : transition.config.pose_dim], pose)
            if self.rate_gain < 1:
                rates = slice(transition.config.pose_dim, 2 * transition.config.pose_dim)
                state[:, rates] = torch.lerp(previous[:, rates], state[:, rates], self.rate_gain)
        output.SetFromVector(state[0].cpu().numpy().astype(float))

    def _update(self, context, discrete_state):
        discrete_state.set_value(self._previous, self._output.Eval(context))
        discrete_state.set_value(self._started, [1.0])


class CameraPoses:
    """A Dynamics-Net's pose vectors of the camera's view of the cart-pole at given plant
    states (x, θ, ẋ, θ̇), on the model's device; one station, built once."""

    def __init__(self, model):
        self.model = model
        self.station = make_cartpole_station()
        self.context = self.station.CreateDefaultContext()
        self.station.GetInputPort("force").FixValue(self.context, [0.0])
        self.plant = self.station.GetSubsystemByName("plant")
        self.plant_context = self.plant.GetMyMutableContextFromRoot(self.context)
        self.cloud = self.station.GetOutputPort("camera0.point_cloud")

    def __call__(self, state: np.ndarray) -> torch.Tensor:
        self.plant.SetPositionsAndVelocities(self.plant_context, state)
        cloud = np.asarray(self.cloud.Eval(self.context), np.float32)
        with torch.no_grad():
            pose, _ = self.model.encode(torch.from_numpy(cloud)[None].to(module_device(self.model)))
        return pose[0]


MPPI_PRESETS["learned"] = MPPIConfig(
    samples=20000, horizon=30, temperature=0.1, noise_sigma=0.6 * MAX_FORCE,
    control_min=-MAX_FORCE, control_max=MAX_FORCE, normalize_costs=True,
)  # fmt: skip
"""The thesis's 20000 rollouts for the learned models, over the ground truth's 30 steps:
the thesis's 8 (0.16 s) are too short for our cart-pole, on which even MPPI on the exact
model does not balance with horizons of 8-20 steps. The temperature
is the one at which the shipped Linear model balanced best; on the exact model it does
not balance (the "exact" preset's rule does), nor does the Linear model at that rule."""
LEARNED_RATE_GAIN = 0.5
"""The learned models' `PoseStateEstimator.rate_gain`."""


def learned_controller(
    model,
    config: MPPIConfig = MPPI_PRESETS["learned"],
    seed: int = 0,
    rate_gain: float = LEARNED_RATE_GAIN,
    memory: bool = True,
):
    """MPPI in the model's pose space towards the encoded upright goal image, and the
    observer that feeds it (for CartPoleLoop(..., observer=..., cameras=True)), its pose
    rate low-passed by `rate_gain` and its memory kept or not (`memory`;
    PoseStateEstimator); both run on the model's device."""
    from diagrams.cartpole.scene import upright_state
    from learned_systems.dynamics.networks import pose_space_rollout

    goal = CameraPoses(model)(upright_state())
    rollout = pose_space_rollout(model.transition, goal, control_scale=model.config.control_scale)
    mppi = MPPI(rollout, 1, config, module_device(model), seed=seed)
    controller = MPPIController(mppi, model.transition.state_dim)

    def observer(builder, station):
        shape = tuple(station.GetOutputPort("camera0.point_cloud").Allocate().get_value().shape[1:])
        estimator = builder.AddSystem(PoseStateEstimator(model, shape, rate_gain, memory))
        builder.Connect(
            station.GetOutputPort("camera0.point_cloud"), estimator.GetInputPort("point_cloud")
        )
        builder.Connect(controller.get_output_port(), estimator.GetInputPort("force"))
        return estimator.get_output_port()

    return controller, observer


@dc.dataclass
class CartPoleResult:
    states: np.ndarray
    forces: np.ndarray
    costs: np.ndarray
    compute_s: np.ndarray

    @property
    def average_cost(self) -> float:
        return float(self.costs.mean())

    @property
    def balanced(self) -> bool:
        """Pole within BALANCE_DEG of upright for the last BALANCE_SECONDS, cart on the
        rail throughout."""
        tail = self.states[-int(round(BALANCE_SECONDS / DT)) :]
        off = np.degrees(np.abs(angle_from_upright(tail[:, 1])))
        return bool(np.all(off < BALANCE_DEG) and np.all(np.abs(self.states[:, 0]) < RAIL))

    @property
    def control_hz(self) -> float:
        return float(1.0 / np.median(self.compute_s))

    def summary(self) -> dict:
        return {
            "steps": len(self.costs),
            "average_cost": self.average_cost,
            "balanced": self.balanced,
            "control_hz": self.control_hz,
            "final_state": self.states[-1].tolist(),
        }


def ground_truth_controller(config: MPPIConfig = MPPI_PRESETS["ground_truth"], seed: int = 0):
    cost = CartPoleCost()
    return MPPIController(MPPI(SimulatorRollouts(cost), 1, config, seed=seed), 4)


MPPI_PRESETS["exact"] = MPPIConfig(
    samples=20000, horizon=30, noise_sigma=0.6 * MAX_FORCE,
    control_min=-MAX_FORCE, control_max=MAX_FORCE, effective_fraction=0.1,
)  # fmt: skip
"""The exact model at the learned models' counts, its temperature set for an effective
sample size of 10% of the samples: on it the learned models' own setting (temperature 0.1
of the costs' spread) does not balance the pole."""


def exact_controller(
    config: MPPIConfig = MPPI_PRESETS["exact"], seed: int = 0, device: str | torch.device = "cpu"
):
    """MPPI on the true state with `ExactCartPole` rollouts, batched on `device`: the
    ground truth at the learned models' sample counts."""
    rollout = batched_rollout(ExactCartPole(), CartPoleCost())
    return MPPIController(MPPI(rollout, 1, config, device, seed=seed), 4)


class CartPoleLoop:
    """The closed loop: cart-pole station -> `controller` (state in, force out) -> force,
    with an optional `observer` (a callable adding the systems that turn the station's
    outputs into the controller's state, returning the port to feed it; the default is
    the true state), MCAP logging and Meshcat."""

    def __init__(
        self,
        controller: MPPIController,
        observer: Callable | None = None,
        cameras: bool = False,
        log_path: str | Path | None = None,
        meshcat=None,
    ):
        builder = DiagramBuilder()
        station = builder.AddSystem(make_cartpole_station(cameras=cameras, meshcat=meshcat))
        self.controller = builder.AddSystem(controller)
        source = station.GetOutputPort("state") if observer is None else observer(builder, station)
        builder.Connect(source, controller.get_input_port())
        builder.Connect(controller.get_output_port(), station.GetInputPort("force"))
        self.log = None
        if log_path is not None:
            self.log = McapFile(log_path)
            self.log.add_metadata("structdyn", {"git_commit": git_commit(), "task": "cartpole"})
            streams = [
                json_stream(
                    "/cartpole/state",
                    station.GetOutputPort("state"),
                    "cartpole.State",
                    _values,
                    DT,
                    {"value": NUMBERS},
                ),
                json_stream(
                    "/cartpole/force",
                    controller.get_output_port(),
                    "cartpole.Force",
                    _values,
                    DT,
                    {"value": NUMBERS},
                ),
            ]
            logger = builder.AddSystem(McapLogger(self.log, streams))
            for stream, ports in zip(streams, logger._ports, strict=True):
                builder.Connect(stream.sources[0], ports[0])
        self.diagram = builder.Build()
        self.station = station
        self.simulator = Simulator(self.diagram)
        self.context = self.simulator.get_mutable_context()

    def run(self, initial_state: np.ndarray, steps: int = 300) -> CartPoleResult:
        """Starts from `initial_state` (4) and runs `steps` control steps of DT."""
        self.diagram.SetDefaultContext(self.context)
        self.context.SetTime(0.0)
        plant = self.station.GetSubsystemByName("plant")
        plant.SetPositionsAndVelocities(
            plant.GetMyMutableContextFromRoot(self.context), initial_state
        )
        self.controller.mppi.reset()
        self.controller.compute_times.clear()
        self.simulator.Initialize()
        states, forces = [], []
        state_port = self.station.GetOutputPort("state")
        force_port = self.controller.get_output_port()
        station_context = self.station.GetMyContextFromRoot(self.context)
        controller_context = self.controller.GetMyContextFromRoot(self.context)
        for k in range(steps):
            self.simulator.AdvanceTo((k + 1) * DT)
            states.append(np.array(state_port.Eval(station_context)))
            forces.append(np.array(force_port.Eval(controller_context)))
        states, forces = np.array(states), np.array(forces)
        costs = CartPoleCost()(torch.from_numpy(states), torch.from_numpy(forces)).numpy()
        return CartPoleResult(states, forces, costs, np.array(self.controller.compute_times))

    def close(self) -> None:
        if self.log is not None:
            self.log.close()


def _values(value) -> dict:
    return {"value": np.asarray(value, float).tolist()}
