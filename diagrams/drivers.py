"""Joint-level drivers that turn user commands into targets for the plant's PD actuators."""

from __future__ import annotations

import logging

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import BasicVector, LeafSystem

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
             desired_state input; commanded_position, commanded_velocity (n_commanded).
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

        n, m = self._num_actuated, len(self._commanded)
        self._command = self.DeclareVectorInputPort("velocity_command", m)
        # State: [position targets (n); applied velocities (n)].
        self._state = self.DeclareDiscreteState(np.concatenate([initial, np.zeros(n)]))
        self.DeclarePeriodicDiscreteUpdateEvent(control_period, 0.0, self._integrate)
        for instance in sorted({a.model_instance() for a in actuators}, key=int):
            rows = [k for k, a in enumerate(actuators) if a.model_instance() == instance]
            self.DeclareVectorOutputPort(
                f"desired_state_{plant.GetModelInstanceName(instance)}",
                2 * len(rows),
                lambda context, output, rows=rows: self._calc_desired_state(context, output, rows),
                prerequisites_of_calc={self.xd_ticket()},
            )
        self.DeclareVectorOutputPort(
            "commanded_position",
            m,
            lambda c, o: o.SetFromVector(self._targets(c)[self._commanded]),
            prerequisites_of_calc={self.xd_ticket()},
        )
        self.DeclareVectorOutputPort(
            "commanded_velocity",
            m,
            lambda c, o: o.SetFromVector(self._velocities(c)[self._commanded]),
            prerequisites_of_calc={self.xd_ticket()},
        )

    @property
    def joint_lower_limits(self) -> np.ndarray:
        return self._lower[self._commanded].copy()

    @property
    def joint_upper_limits(self) -> np.ndarray:
        return self._upper[self._commanded].copy()

    def _targets(self, context) -> np.ndarray:
        return context.get_discrete_state(self._state).value()[: self._num_actuated]

    def _velocities(self, context) -> np.ndarray:
        return context.get_discrete_state(self._state).value()[self._num_actuated :]

    def set_commanded_positions(self, context, positions: np.ndarray) -> None:
        """Resets the targets of the commanded joints (clamped to their limits)."""
        state = context.get_mutable_discrete_state(self._state)
        value = state.value().copy()
        rows = self._commanded
        value[rows] = np.clip(positions, self._lower[rows], self._upper[rows])
        value[self._num_actuated :] = 0.0
        state.set_value(value)

    def _integrate(self, context, discrete_state):
        n = self._num_actuated
        value = context.get_discrete_state(self._state).value().copy()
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
        previous = value[rows]
        value[rows] = np.clip(
            previous + self._period * command, self._lower[rows], self._upper[rows]
        )
        value[n:] = 0.0
        value[n + rows] = (value[rows] - previous) / self._period
        discrete_state.get_mutable_vector(self._state).SetFromVector(value)

    def _calc_desired_state(self, context, output: BasicVector, rows: list[int]):
        output.SetFromVector(
            np.concatenate([self._targets(context)[rows], self._velocities(context)[rows]])
        )


class GravityCompensation(LeafSystem):
    """Feed-forward actuation that cancels gravity on every actuated joint, as the real
    robots' controllers do: u = -Bᵀ τ_g(q) (N·m or N), from the plant's own model.

    Ports: input `state` (plant [q; v]); output `actuation` (num_actuators), for the
    plant's actuation input (added to the PD actuators' output before effort limits)."""

    def __init__(self, plant: MultibodyPlant):
        super().__init__()
        self._plant = plant
        self._plant_context = plant.CreateDefaultContext()
        self._B_transpose = plant.MakeActuationMatrix().T
        self._nq = plant.num_positions()
        self._state = self.DeclareVectorInputPort(
            "state", plant.num_positions() + plant.num_velocities()
        )
        self.DeclareVectorOutputPort(
            "actuation",
            plant.num_actuators(),
            self._calc_actuation,
            prerequisites_of_calc={self._state.ticket()},
        )

    def _calc_actuation(self, context, output: BasicVector):
        q = self._state.Eval(context)[: self._nq]
        self._plant.SetPositions(self._plant_context, q)
        gravity = self._plant.CalcGravityGeneralizedForces(self._plant_context)
        output.SetFromVector(-self._B_transpose @ gravity)
