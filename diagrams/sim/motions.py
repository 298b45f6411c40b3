"""Open-loop joint-velocity motions for driving a station without a controller."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


class SinusoidalJointVelocity(LeafSystem):
    """v_i(t) = amplitude_i · 2π f · cos(2π f t + φ_i) (rad/s): the velocity of a
    position sinusoid q_i(t) = q_i(0) + amplitude_i · sin(2π f t + φ_i) − amplitude_i sin φ_i.

    Output: `velocity_command` (n). Phases are spread evenly so that joints do not move in
    lockstep."""

    def __init__(self, amplitudes: np.ndarray, frequency: float = 0.25):
        super().__init__()
        self._amplitudes = np.asarray(amplitudes, float)
        self._omega = 2 * np.pi * frequency
        n = len(self._amplitudes)
        self._phases = np.linspace(0, np.pi, n, endpoint=False)
        self.DeclareVectorOutputPort("velocity_command", n, self._calc_velocity)

    def _calc_velocity(self, context, output: BasicVector):
        t = context.get_time()
        output.SetFromVector(
            self._amplitudes * self._omega * np.cos(self._omega * t + self._phases)
        )
