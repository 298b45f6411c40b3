"""Task metrics as systems: what a run is judged by, computed inside the diagram so that it
is logged with everything else."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import LeafSystem


class JointGoalError(LeafSystem):
    """joint_state [q; v] (n + n) -> error = q − q_goal (n), in degrees.

    The goal lives in the context's discrete state (`set_goal`, rad), so one diagram serves
    many tasks."""

    def __init__(self, num_joints: int):
        super().__init__()
        self._n = num_joints
        self._state = self.DeclareVectorInputPort("joint_state", 2 * num_joints)
        self._goal = self.DeclareDiscreteState(num_joints)
        self.DeclareVectorOutputPort(
            "error_deg",
            num_joints,
            self._calc_error,
            prerequisites_of_calc={self._state.ticket(), self.xd_ticket()},
        )

    def set_goal(self, context, goal: np.ndarray) -> None:
        goal = np.asarray(goal, float)
        if goal.shape != (self._n,):
            raise ValueError(f"goal must hold {self._n} joint positions, not {goal.shape}")
        context.get_mutable_discrete_state(self._goal).SetFromVector(goal)

    def _calc_error(self, context, output):
        q = self._state.Eval(context)[: self._n]
        goal = context.get_discrete_state(self._goal).value()
        output.SetFromVector(np.degrees(q - goal))
