"""The IVG tabletop tasks (thesis 4.5.2): what is on the table, what is rewarded, what the
agent sees; and the diagram systems that compute rewards and proprioception.

A task's reward has M channels; the first is the task itself (the "extrinsic" task of the
multi-task set-up), the others are its auxiliary ("intrinsic") tasks. Single tasks have
M = 1.
"""

from __future__ import annotations

import dataclasses as dc
from collections.abc import Callable

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import LeafSystem

from diagrams.tabletop import rewards
from diagrams.tabletop.rewards import SceneState
from diagrams.tabletop.scene import (
    ARM_JOINTS,
    FINGER_JOINTS,
    OBJECT_HALF_HEIGHTS,
    TABLE_HEIGHT,
    TCP_FRAME,
)

CUBES = ("red_cube", "blue_cube")
MATCH_TARGETS = {
    "red_cube": np.array([0.60, 0.15, TABLE_HEIGHT + 0.025]),
    "blue_cube": np.array([0.60, -0.15, TABLE_HEIGHT + 0.025]),
}
"""The fixed goal positions (world, m) of the Match Positions task."""

REWARD_CHANNELS: dict[str, Callable[[SceneState], float]] = {
    "lift_red": lambda s: rewards.lift(s, "red_cube"),
    "lift_blue": lambda s: rewards.lift(s, "blue_cube"),
    "stack_red": lambda s: rewards.stack(s, "red_cube", "blue_cube"),
    "stack_blue": lambda s: rewards.stack(s, "blue_cube", "red_cube"),
    "match_positions": lambda s: rewards.match_positions(s, MATCH_TARGETS),
    "reach_red": lambda s: rewards.reach(s, "red_cube"),
    "reach_blue": lambda s: rewards.reach(s, "blue_cube"),
    "move_blue": lambda s: rewards.move(s, "blue_cube"),
}


@dc.dataclass(frozen=True)
class TabletopTask:
    """One task: its reward channels (names in REWARD_CHANNELS), an optional distractor
    object, the proprioception delay (control steps) and whether the red cube switches
    colour in the images."""

    name: str
    channels: tuple[str, ...]
    distractor: str | None = None
    proprio_delay: int = 0
    colour_switch: bool = False

    @property
    def objects(self) -> list[str]:
        return [*CUBES, *([self.distractor] if self.distractor else [])]


def _tasks() -> dict[str, TabletopTask]:
    base = {
        "Reach-R": ("reach_red",),
        "Lift-R": ("lift_red",),
        "Lift-B": ("lift_blue",),
        "Stack-R": ("stack_red",),
        "Stack-B": ("stack_blue",),
        "MatchPositions": ("match_positions",),
    }
    tasks = {name: TabletopTask(name, channels) for name, channels in base.items()}
    for name in ("Lift-R", "Stack-R"):
        for suffix, distractor in (("YellowCube", "yellow_cube"), ("YellowBall", "yellow_ball")):
            full = f"{name}-{suffix}"
            tasks[full] = TabletopTask(full, base[name], distractor=distractor)
    tasks["Stack-R-Delayed"] = TabletopTask("Stack-R-Delayed", base["Stack-R"], proprio_delay=2)
    tasks["Stack-R-ColourSwitch"] = TabletopTask(
        "Stack-R-ColourSwitch", base["Stack-R"], colour_switch=True
    )
    tasks["MultiTask"] = TabletopTask(
        "MultiTask", ("stack_blue", "reach_red", "reach_blue", "lift_blue", "move_blue")
    )
    return tasks


TASKS = _tasks()


def get_task(name: str) -> TabletopTask:
    """The task called `name`; a ValueError lists the known ones otherwise."""
    if name not in TASKS:
        raise ValueError(f"unknown task {name!r}; known tasks: {', '.join(TASKS)}")
    return TASKS[name]


def term_names(objects: list[str]) -> list[str]:
    """Names of the per-term rewards logged for a scene with `objects`."""
    names = ["grasp"]
    for obj in CUBES:
        if obj in objects:
            names += [f"reach_{obj}", f"height_{obj}"]
    return names + list(REWARD_CHANNELS)


def reward_terms(state: SceneState) -> dict[str, float]:
    """Every logged term (see term_names) for one scene state."""
    terms = {"grasp": rewards.grasp(state)}
    for obj in CUBES:
        terms[f"reach_{obj}"] = rewards.reach(state, obj)
        terms[f"height_{obj}"] = rewards.height(state, obj)
    terms.update({name: channel(state) for name, channel in REWARD_CHANNELS.items()})
    return terms


class TabletopReward(LeafSystem):
    """Rewards of a task from the plant's body poses and velocities and the grasp sensor.

    Ports: inputs body_poses, body_spatial_velocities (the plant's), grasp (1); outputs
    rewards (M, the task's channels) and terms (every term of `term_names`, for logs)."""

    def __init__(self, plant: MultibodyPlant, task: TabletopTask):
        super().__init__()
        self.task = task
        self.term_names = term_names(task.objects)
        gripper = plant.GetModelInstanceByName(TCP_FRAME[0])
        self._tcp = int(plant.GetBodyByName(TCP_FRAME[1], gripper).index())
        self._objects = {name: int(plant.GetBodyByName(name).index()) for name in task.objects}
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()])
        )
        self._velocities = self.DeclareAbstractInputPort(
            "body_spatial_velocities", AbstractValue.Make([SpatialVelocity()])
        )
        self._grasp = self.DeclareVectorInputPort("grasp", 1)
        self._channel_rows = [self.term_names.index(name) for name in task.channels]
        self.DeclareVectorOutputPort("rewards", len(task.channels), self._calc_rewards)
        self._terms = self.DeclareVectorOutputPort("terms", len(self.term_names), self._calc_terms)

    def _calc_rewards(self, context, output):
        # the channels are among the terms: read them from the (cached) terms port
        output.SetFromVector(self._terms.Eval(context)[self._channel_rows])

    def _calc_terms(self, context, output):
        terms = reward_terms(self.scene_state(context))
        output.SetFromVector([terms[name] for name in self.term_names])

    def scene_state(self, context) -> SceneState:
        poses = self._poses.Eval(context)
        velocities = self._velocities.Eval(context)
        return SceneState(
            tcp=poses[self._tcp].translation(),
            positions={n: poses[b].translation() for n, b in self._objects.items()},
            velocities={n: velocities[b].translational() for n, b in self._objects.items()},
            grasp=bool(self._grasp.Eval(context)[0] > 0.5),
            table_height=TABLE_HEIGHT,
            half_heights={n: OBJECT_HALF_HEIGHTS[n] for n in self._objects},
        )


PROPRIO_SIZE = 17
PROPRIO_NAMES = (
    [f"{j}.position" for j in ARM_JOINTS]
    + [f"{j}.velocity" for j in ARM_JOINTS]
    + ["finger.position", "finger.velocity", "grasp"]
)


class Proprioception(LeafSystem):
    """The 17-D proprioception of thesis Table 4.1: arm joint positions (7, rad) and
    velocities (7, rad/s), finger position and velocity (the mean opening of the two
    fingers, m and m/s), grasp flag. (The delayed variant of the partially observed task
    is applied by the environment, which knows the control steps.)

    Ports: inputs state (the plant's [q; v]), grasp (1); output proprioception (17)."""

    def __init__(self, plant: MultibodyPlant):
        super().__init__()
        nq = plant.num_positions()
        arm = [plant.GetJointByName(n) for n in ARM_JOINTS]
        fingers = [plant.GetJointByName(n) for n in FINGER_JOINTS]
        self._q = np.array([j.position_start() for j in arm])
        self._v = nq + np.array([j.velocity_start() for j in arm])
        self._fq = np.array([j.position_start() for j in fingers])
        self._fv = nq + np.array([j.velocity_start() for j in fingers])
        self._state = self.DeclareVectorInputPort("state", nq + plant.num_velocities())
        self._grasp = self.DeclareVectorInputPort("grasp", 1)
        self.DeclareVectorOutputPort("proprioception", PROPRIO_SIZE, self._output)

    def _output(self, context, output):
        x = self._state.Eval(context)
        output.SetFromVector(
            np.concatenate(
                [
                    x[self._q],
                    x[self._v],
                    [x[self._fq].mean(), x[self._fv].mean()],
                    self._grasp.Eval(context),
                ]
            )
        )
