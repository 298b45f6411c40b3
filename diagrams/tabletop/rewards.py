"""The shaped rewards of the IVG tabletop tasks (thesis Appendix A.1), as pure functions.

Positions are in the world frame (m, z up); an object's position is its centre. Heights are
measured from the table top to the object's bottom (`SceneState.lift_height`), so an object
resting on the table is at height 0 and HEIGHT(O, 0.03) starts to grow once it is lifted
by 3 cm.

Where A.1 is silent or inconsistent we choose, and say so here:
* ABOVE(O1, O2) measures d(O1, O2 + offset) with the offset putting O1's centre right on
  top of O2 (the sum of their half heights): d(O1, O2) itself is never below 0.05 m for
  two 5 cm cubes, so the tolerance's flat top could never be reached.
* MOVE(O) = tol(d(vel_O, v), 3, 0) in the thesis has a zero margin and no value for v; we
  use lin(|vel_O|, 0, MOVE_SPEED): 0 at rest, 1 at or above MOVE_SPEED.
"""

from __future__ import annotations

import dataclasses as dc

import numpy as np

TOLERANCE_VALUE_AT_MARGIN = 0.05
"""tol(v, ε, r) at |v| = r (A.1: the atanh(√0.95) scale)."""
REACH_BOUND, REACH_MARGIN = 0.02, 0.15
HEIGHT_START, HEIGHT_FULL = 0.03, 0.10
STACK_SWITCH = 0.8
"""STACK uses the stacking terms once HEIGHT(O1) exceeds this."""
MOVE_SPEED = 0.1
"""Object speed (m/s) at which MOVE saturates."""


def tolerance(value: float, bound: float, margin: float) -> float:
    """tol(v, ε, r) of A.1: 1 where |v| < ε, else 1 − tanh²(atanh(√0.95)/r · |v|), which is
    0.05 at |v| = r. A zero margin gives 0 outside the bound."""
    magnitude = abs(float(value))
    if magnitude < bound:
        return 1.0
    if margin <= 0:
        return 0.0
    scale = np.arctanh(np.sqrt(1.0 - TOLERANCE_VALUE_AT_MARGIN))
    return float(1.0 - np.tanh(scale / margin * magnitude) ** 2)


def linear(value: float, lower: float, upper: float) -> float:
    """lin(v, ε_min, ε_max) of A.2: 0 below ε_min, 1 above ε_max, linear between."""
    if value < lower:
        return 0.0
    if value > upper:
        return 1.0
    return float((value - lower) / (upper - lower))


@dc.dataclass(frozen=True)
class SceneState:
    """What the rewards see: TCP and object positions (m), object velocities (m/s), the
    grasp sensor, the table top's height and each object's half height (m)."""

    tcp: np.ndarray
    positions: dict[str, np.ndarray]
    velocities: dict[str, np.ndarray]
    grasp: bool
    table_height: float
    half_heights: dict[str, float]

    def lift_height(self, name: str) -> float:
        """Height (m) of the object's bottom above the table top."""
        return float(self.positions[name][2] - self.table_height - self.half_heights[name])


def reach(state: SceneState, name: str) -> float:
    """REACH(O) = tol(d(TCP, O), 0.02, 0.15)."""
    return tolerance(np.linalg.norm(state.tcp - state.positions[name]), REACH_BOUND, REACH_MARGIN)


def grasp(state: SceneState) -> float:
    """GRASP: the grasp sensor (1 or 0)."""
    return float(state.grasp)


def height(state: SceneState, name: str, start: float = HEIGHT_START) -> float:
    """HEIGHT(O, x) = lin(height of O, x, 0.10)."""
    return linear(state.lift_height(name), start, HEIGHT_FULL)


def lift(state: SceneState, name: str) -> float:
    """LIFT(O) = REACH(O) + 0.5 (GRASP + HEIGHT(O, 0.03)); at most 2."""
    return reach(state, name) + 0.5 * (grasp(state) + height(state, name))


def above(state: SceneState, top: str, bottom: str) -> float:
    """ABOVE(O1, O2) = tol(d(O1, O2 + offset), 0.02, 0.15) · HEIGHT(O1, 0.03)."""
    offset = np.array([0.0, 0.0, state.half_heights[top] + state.half_heights[bottom]])
    distance = np.linalg.norm(state.positions[top] - (state.positions[bottom] + offset))
    return tolerance(distance, REACH_BOUND, REACH_MARGIN) * height(state, top)


def stack(state: SceneState, top: str, bottom: str) -> float:
    """STACK(O1, O2) = LIFT(O1) while HEIGHT(O1) ≤ 0.8, else ABOVE(O1, O2) · NOTGRASP."""
    if height(state, top) <= STACK_SWITCH:
        return lift(state, top)
    return above(state, top, bottom) * (1.0 - grasp(state))


def match_positions(state: SceneState, targets: dict[str, np.ndarray]) -> float:
    """MP = Σ_i tol(d(O_i, t_i), 0.02, 0.15) over the objects with targets."""
    return sum(
        tolerance(np.linalg.norm(state.positions[name] - np.asarray(target)), 0.02, 0.15)
        for name, target in targets.items()
    )


def move(state: SceneState, name: str) -> float:
    """MOVE(O) = lin(|vel_O|, 0, MOVE_SPEED) (see the module doc)."""
    return linear(float(np.linalg.norm(state.velocities[name])), 0.0, MOVE_SPEED)
