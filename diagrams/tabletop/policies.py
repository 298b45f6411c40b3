"""Policies for the tabletop that need no learning: a scripted pick-and-place controller on
the true object poses (it shows that the tasks are solvable and where their rewards peak)
and uniform random actions.

A policy is called with the environment and returns a 5-D action in [-1, 1]."""

from __future__ import annotations

import numpy as np

from diagrams.tabletop.env import TabletopEnv, TabletopState
from diagrams.tabletop.scene import OBJECT_HALF_HEIGHTS, TABLE_HEIGHT
from diagrams.tabletop.tasks import MATCH_TARGETS, TabletopTask

HOVER = 0.10
"""Height (m) above an object at which the gripper lines up before descending."""
LIFT_HEIGHT = 0.17
"""Height (m) of the TCP above the table while carrying (the cube's bottom then ~0.145 m
up: HEIGHT = 1)."""
PRESS = 0.003
"""How far (m) below its resting height a carried cube is put down before release."""
POSITION_TOLERANCE = 0.012
YAW_TOLERANCE = 0.06


class RandomPolicy:
    """Uniform random actions in [-1, 1]^5."""

    def __init__(self, seed: int | None = None):
        self.rng = np.random.default_rng(seed)

    def reset(self) -> None:
        pass

    def __call__(self, env: TabletopEnv) -> np.ndarray:
        return self.rng.uniform(-1.0, 1.0, 5)


def _place_plan(task: TabletopTask) -> list[tuple[str, str | None]]:
    """(object to pick, where to put it: an object to stack on, 'target', or None = hold)."""
    if task.channels[0] in ("stack_red",):
        return [("red_cube", "blue_cube")]
    if task.channels[0] in ("stack_blue",):
        return [("blue_cube", "red_cube")]
    if task.channels[0] == "match_positions":
        return [("red_cube", "target"), ("blue_cube", "target")]
    if task.channels[0] == "lift_blue":
        return [("blue_cube", None)]
    return [("red_cube", None)]


class ScriptedPolicy:
    """Pick (and place) on the true state: line up above the object, turn the wrist to its
    faces, descend, close until the grasp sensor fires, lift; then, for stacking, carry
    over the other cube, lower onto it and let go; for Match Positions, put each cube on its
    target in turn. A lost grasp sends it back to lining up."""

    def __init__(self, task: TabletopTask, gain: float = 0.15):
        self.plan = _place_plan(task)
        self.gain = gain
        """Time constant (s) of the proportional TCP servo."""
        self.reset()

    def reset(self) -> None:
        self.stage = 0
        self.phase = "line_up"
        self.timer = 0

    def __call__(self, env: TabletopEnv) -> np.ndarray:
        state = env.true_state()
        if self.stage >= len(self.plan):
            return self._servo(env, state, state.tcp, grip=-1.0, yaw=state.tcp_yaw)
        obj, destination = self.plan[self.stage]
        p = state.positions[obj]
        table = TABLE_HEIGHT
        yaw = _aligned_yaw(state.tcp_yaw, state.yaws[obj])
        self.timer += 1
        if self.phase == "line_up":
            target = p + [0, 0, HOVER]
            if self._near(state, target) and abs(_wrap(yaw - state.tcp_yaw)) < YAW_TOLERANCE:
                self._go("descend")
            return self._servo(env, state, target, grip=-1.0, yaw=yaw)
        if self.phase == "descend":
            if np.linalg.norm(state.tcp[:2] - p[:2]) > 0.03:
                self._go("line_up")
            if self._near(state, p, 0.006):
                self._go("close")
            return self._servo(env, state, p, grip=-1.0, yaw=yaw)
        if self.phase == "close":
            if state.grasp:
                self._go("lift")
            elif self.timer > 20:
                self._go("line_up")
            return self._servo(env, state, p, grip=1.0, yaw=state.tcp_yaw)
        if not state.grasp and self.phase in ("lift", "carry", "lower"):
            self._go("line_up")
            return self._servo(env, state, state.tcp + [0, 0, 0.05], grip=-1.0, yaw=state.tcp_yaw)
        goal = self._destination(state, destination)
        if self.phase == "lift":
            target = np.array([state.tcp[0], state.tcp[1], table + LIFT_HEIGHT])
            if self._near(state, target, 0.02) and goal is not None:
                self._go("carry")
            return self._servo(env, state, target, grip=1.0, yaw=state.tcp_yaw)
        if self.phase == "carry":
            target = np.array([goal[0], goal[1], table + LIFT_HEIGHT])
            if self._near(state, target):
                self._go("lower")
            return self._servo(env, state, target, grip=1.0, yaw=state.tcp_yaw)
        if self.phase == "lower":
            # the held cube's centre follows the TCP: put it where the goal says
            if self._near(state, goal + (state.tcp - p), 0.006) or self.timer > 40:
                self._go("release")
            return self._servo(env, state, goal + (state.tcp - p), grip=1.0, yaw=state.tcp_yaw)
        if self.phase == "release":
            if state.finger_opening > 0.04:
                self._go("retreat")
            return self._servo(env, state, state.tcp, grip=-1.0, yaw=state.tcp_yaw)
        target = np.array([state.tcp[0], state.tcp[1], table + LIFT_HEIGHT])
        if self._near(state, target, 0.02):
            self.stage += 1
            self._go("line_up")
        return self._servo(env, state, target, grip=-1.0, yaw=state.tcp_yaw)

    def _destination(self, state: TabletopState, destination: str | None) -> np.ndarray | None:
        """Where the held cube's centre should end: on top of another cube or its target."""
        obj = self.plan[self.stage][0]
        if destination is None:
            return None
        # a little low (PRESS), so that the cube rests on its support before it is let go
        if destination == "target":
            return MATCH_TARGETS[obj] - [0, 0, PRESS]
        offset = OBJECT_HALF_HEIGHTS[obj] + OBJECT_HALF_HEIGHTS[destination] - PRESS
        return state.positions[destination] + [0, 0, offset]

    def _go(self, phase: str) -> None:
        self.phase, self.timer = phase, 0

    @staticmethod
    def _near(state: TabletopState, target, tolerance: float = POSITION_TOLERANCE) -> bool:
        return bool(np.linalg.norm(state.tcp - target) < tolerance)

    def _servo(self, env: TabletopEnv, state: TabletopState, target, grip: float, yaw: float):
        config = env.config
        action = np.zeros(5)
        action[:3] = (np.asarray(target) - state.tcp) / (self.gain * config.max_tcp_speed)
        action[3] = grip
        action[4] = _wrap(yaw - state.tcp_yaw) / (self.gain * config.max_wrist_rate)
        return np.clip(action, -1.0, 1.0)


def _wrap(angle: float) -> float:
    return float((angle + np.pi) % (2 * np.pi) - np.pi)


def _aligned_yaw(tcp_yaw: float, object_yaw: float) -> float:
    """The yaw nearest tcp_yaw at which the fingers face the sides of a cube of yaw
    object_yaw (cubes look the same every quarter turn)."""
    offset = (object_yaw - tcp_yaw + np.pi / 4) % (np.pi / 2) - np.pi / 4
    return tcp_yaw + offset


POLICIES = ("scripted", "random")


def make_policy(name: str, task: TabletopTask, seed: int | None = None):
    """The policy called `name` (one of POLICIES) for `task`; `seed` seeds a random one."""
    if name == "scripted":
        return ScriptedPolicy(task)
    if name == "random":
        return RandomPolicy(seed)
    raise ValueError(f"unknown policy {name!r}; known: {', '.join(POLICIES)}")
