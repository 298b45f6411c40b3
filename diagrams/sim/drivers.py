"""Joint-level drivers that turn user commands into targets for the plant's PD actuators."""

from __future__ import annotations

import logging

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import Diagram, DiagramBuilder, DiscreteStateIndex, LeafSystem
from pydrake.systems.primitives import MatrixGain

log = logging.getLogger(__name__)


class JointVelocityDriver(LeafSystem):
    """Integrates joint-velocity commands into position targets for PD-controlled actuators.

    Every actuated joint of `plant` gets a target. The `commanded_joints` follow the
    `velocity_command` input (rad/s or m/s, in the order given), clipped to
    `velocity_scale` times each joint's velocity limit and integrated every
    `control_period` seconds; every target is clamped to its joint's position limits, so
    the command can never drive a target past a limit. Other actuated joints hold their
    initial positions. A non-finite command entry counts as 0 (and is logged once).

    Ports:
      input  velocity_command (n_commanded) — unconnected means "hold".
      output desired_state_<model instance> ([q_d; v_d] for that instance's actuators),
             one per model instance with actuators, ready for the plant's
             desired_state input (state outputs: the plant reads them without a Python
             call); commanded_position, commanded_velocity (n_commanded).
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        commanded_joints: list[str],
        initial_positions: np.ndarray,
        control_period: float,
        velocity_scale: float = 1.0,
    ):
        super().__init__()
        actuators = [plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices()]
        joints = [a.joint() for a in actuators]
        if any(j.num_positions() != 1 for j in joints):
            raise ValueError("JointVelocityDriver supports only single-dof actuated joints")
        names = [j.name() for j in joints]
        unknown = [n for n in commanded_joints if n not in names]
        if unknown:
            raise ValueError(f"commanded joints {unknown} are not actuated joints of the plant")
        self._period = control_period
        self._lower = np.array([j.position_lower_limits()[0] for j in joints])
        self._upper = np.array([j.position_upper_limits()[0] for j in joints])
        velocity_limits = np.array([j.velocity_upper_limits()[0] for j in joints])
        self._commanded = np.array([names.index(n) for n in commanded_joints], dtype=int)
        self._max_velocity = velocity_scale * velocity_limits[self._commanded]
        self._num_actuated = len(joints)
        initial = np.clip(np.asarray(initial_positions, float), self._lower, self._upper)
        self._warned_non_finite = False

        m = len(self._commanded)
        self._command = self.DeclareVectorInputPort("velocity_command", m)
        # State: one group per model instance with actuators, [position targets; applied
        # velocities] of its actuators (rows of the actuator list), which is the plant's
        # desired state for that instance: its port is a state output, no Python per step.
        self._groups: list[tuple[np.ndarray, DiscreteStateIndex]] = []
        for instance in sorted({a.model_instance() for a in actuators}, key=int):
            rows = np.array([k for k, a in enumerate(actuators) if a.model_instance() == instance])
            group = self.DeclareDiscreteState(np.concatenate([initial[rows], np.zeros(len(rows))]))
            self._groups.append((rows, group))
            self.DeclareStateOutputPort(
                f"desired_state_{plant.GetModelInstanceName(instance)}", group
            )
        self.DeclarePeriodicDiscreteUpdateEvent(control_period, 0.0, self._integrate)
        self.DeclareVectorOutputPort(
            "commanded_position",
            m,
            lambda c, o: o.SetFromVector(self._state(c)[0][self._commanded]),
            prerequisites_of_calc={self.xd_ticket()},
        )
        self.DeclareVectorOutputPort(
            "commanded_velocity",
            m,
            lambda c, o: o.SetFromVector(self._state(c)[1][self._commanded]),
            prerequisites_of_calc={self.xd_ticket()},
        )

    @property
    def joint_lower_limits(self) -> np.ndarray:
        return self._lower[self._commanded].copy()

    @property
    def joint_upper_limits(self) -> np.ndarray:
        return self._upper[self._commanded].copy()

    def _state(self, context) -> tuple[np.ndarray, np.ndarray]:
        """(position targets, applied velocities) of every actuator, in actuator order."""
        targets, velocities = np.empty(self._num_actuated), np.empty(self._num_actuated)
        for rows, group in self._groups:
            value = context.get_discrete_state(group).value()
            targets[rows], velocities[rows] = value[: len(rows)], value[len(rows) :]
        return targets, velocities

    def _write(self, discrete_state, targets: np.ndarray, velocities: np.ndarray) -> None:
        for rows, group in self._groups:
            discrete_state.get_mutable_vector(group).SetFromVector(
                np.concatenate([targets[rows], velocities[rows]])
            )

    def set_commanded_positions(self, context, positions: np.ndarray) -> None:
        """Resets the targets of the commanded joints (clamped to their limits)."""
        targets = self._state(context)[0]
        rows = self._commanded
        targets[rows] = np.clip(positions, self._lower[rows], self._upper[rows])
        self._write(context.get_mutable_discrete_state(), targets, np.zeros(self._num_actuated))

    def _integrate(self, context, discrete_state):
        targets = self._state(context)[0]
        command = np.zeros(len(self._commanded))
        if self._command.HasValue(context):
            command = np.array(self._command.Eval(context), dtype=float)
            if not np.all(np.isfinite(command)):
                if not self._warned_non_finite:
                    log.warning("non-finite velocity command %s treated as 0", command)
                    self._warned_non_finite = True
                command = np.where(np.isfinite(command), command, 0.0)
        command = np.clip(command, -self._max_velocity, self._max_velocity)
        rows = self._commanded
        previous = targets[rows]
        targets[rows] = np.clip(
            previous + self._period * command, self._lower[rows], self._upper[rows]
        )
        velocities = np.zeros(self._num_actuated)
        velocities[rows] = (targets[rows] - previous) / self._period
        self._write(discrete_state, targets, velocities)


def gravity_compensation(plant: MultibodyPlant) -> Diagram:
    """Feed-forward actuation that cancels gravity on every actuated joint, as the real
    robots' controllers do: u = -Bᵀ τ_g(q) (N·m or N), from the plant's own model, in
    Drake's own systems (InverseDynamics in gravity-compensation mode, then Bᵀ): no
    Python runs at the plant's steps.

    Ports: input `state` (plant [q; v]); output `actuation` (num_actuators), for the
    plant's actuation input (added to the PD actuators' output before effort limits)."""
    builder = DiagramBuilder()
    inverse = builder.AddSystem(
        InverseDynamics(plant, InverseDynamics.InverseDynamicsMode.kGravityCompensation)
    )
    selection = builder.AddSystem(MatrixGain(plant.MakeActuationMatrix().T))
    builder.Connect(inverse.get_output_port_generalized_force(), selection.get_input_port())
    builder.ExportInput(inverse.get_input_port_estimated_state(), "state")
    builder.ExportOutput(selection.get_output_port(), "actuation")
    return builder.Build()
