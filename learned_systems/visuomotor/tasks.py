"""The servo benchmark's tasks (thesis 3.5.6): start and goal configurations drawn in the
joint box of a model's training data, Table 3.2's perturbations of the scene or camera,
and the joint limits and prediction horizon a loop takes from its model."""

from __future__ import annotations

import copy
import dataclasses as dc

import numpy as np
from pydrake.systems.framework import DiagramBuilder

from diagrams.data.baxter import BaxterGenerator, arm_motion_bounds
from diagrams.data.common import ArmMotionConfig, DatasetConfig
from diagrams.sim.scenarios import Scenario, load_scenario, with_model

SUCCESS_DEG = 2.5
"""A task succeeds when every joint ends within this many degrees of the goal."""


@dc.dataclass
class Perturbation:
    """Changes to the scene or the camera path for one servoing condition (Table 3.2)."""

    camera_translation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """m, added to the camera's position (world frame)."""
    camera_advance: float = 0.0
    """m, added to the camera's position along its optical axis (forward)."""
    camera_rotation_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    """Roll-pitch-yaw (deg, world axes) composed onto the camera's orientation about its
    position: a yaw pans it, positive to the left."""
    camera_before_targets: bool = False
    """True: the camera is in its new pose from the start, so the targets are seen from it
    too (thesis 3.5.6's camera variations: a view unlike the training data's).
    False: it moves after the targets are seen, and every target in its frame is off."""
    occluder: bool = False
    """A 12 x 12 x 30 cm block between the camera and the arm."""
    distractor: bool = False
    """A 10 cm ball swinging through the view on a 50 cm rod."""
    depth_noise: str | None = None
    """'scaled' or 'unscaled' Gaussian depth noise (thesis Table 2.2) on every frame."""


PERTURBATIONS = {
    "none": Perturbation(),
    "camera_moved": Perturbation(
        camera_translation=(0.0, 0.05, 0.03), camera_rotation_deg=(0.0, 0.0, 3.0)
    ),
    "camera_forward": Perturbation(camera_advance=0.10, camera_before_targets=True),
    "camera_left": Perturbation(camera_rotation_deg=(0.0, 0.0, 10.0), camera_before_targets=True),
    "camera_right": Perturbation(camera_rotation_deg=(0.0, 0.0, -10.0), camera_before_targets=True),
    "occlusion": Perturbation(occluder=True),
    "distractor": Perturbation(distractor=True),
    "depth_noise": Perturbation(depth_noise="scaled"),
}


OCCLUDER_POSITION = (0.71, -0.32, 1.64)
"""m, world: 45% of the way from the benchmark goals' mean elbow and hand position to the
camera, so it hides part of the arm in most tasks."""


DISTRACTOR_PIVOT = (0.60, -0.38, 2.09)
"""m, world: 50 cm above a point 30% of the way from the arm's mean position to the camera,
so the ball swings across the view in front of the arm (±28 cm)."""


DISTRACTOR_START = 0.6  # rad


def perturbed_scenario(scenario: Scenario, perturbation: Perturbation) -> Scenario:
    """A copy of `scenario` with the perturbation's objects added (ServoLoop moves the
    camera, before or after the targets are seen as `camera_before_targets` says)."""
    scenario = copy.deepcopy(scenario)
    if perturbation.occluder:
        file = "package://structdyn/objects/occluder.sdf"
        scenario = with_model(scenario, "occluder", file, "occluder", OCCLUDER_POSITION)
    if perturbation.distractor:
        file = "package://structdyn/objects/swinging_ball.sdf"
        scenario = with_model(scenario, "swinging_ball", file, "pivot", DISTRACTOR_PIVOT)
        scenario.initial_positions["distractor_swing"] = DISTRACTOR_START
    return scenario


@dc.dataclass
class ServoTask:
    """Start and goal positions of the 7 right-arm joints (rad)."""

    start: list[float]
    goal: list[float]


def benchmark_tasks(
    count: int = 11,
    seed: int = 0,
    error_deg: float = 25.0,
    perturbed_joints: int = 6,
    box: tuple[np.ndarray, np.ndarray] | None = None,
    accept=None,
) -> list[ServoTask]:
    """The thesis's servo benchmark: `count` goals drawn uniformly inside `box` (lower,
    upper, rad: the joint positions the model's training data covered, `data_joint_box`;
    default the default generator's) shrunk by `error_deg` on every joint, each started
    `error_deg` away, with random signs, on the first `perturbed_joints` joints (the last,
    the wrist roll, barely changes the cloud), so that starts and goals lie in the box.
    `accept(q) -> bool`, when given, keeps only the tasks whose start and goal pass it
    (e.g. `arm_in_view`), drawing on (at most `ACCEPT_TRIES` per task) from the same
    stream."""
    lower, upper = data_joint_box() if box is None else box
    rng = np.random.default_rng(seed)
    offset = np.radians(error_deg)
    low, high = np.asarray(lower) + offset, np.asarray(upper) - offset
    if np.any(low > high):
        raise ValueError(
            f"a {error_deg} deg error does not fit in the joint box "
            f"{np.round(lower, 3)} .. {np.round(upper, 3)} rad"
        )
    tasks, tries = [], 0
    while len(tasks) < count:
        if tries == ACCEPT_TRIES * count:
            raise ValueError(
                f"only {len(tasks)} of {tries} tasks drawn had their start and goal accepted"
            )
        tries += 1
        goal = rng.uniform(low, high)
        start = goal.copy()
        start[:perturbed_joints] += offset * rng.choice([-1.0, 1.0], perturbed_joints)
        if accept is None or (accept(start) and accept(goal)):
            tasks.append(ServoTask(start.tolist(), goal.tolist()))
    return tasks


ACCEPT_TRIES = 50
"""Tasks `benchmark_tasks` draws per task asked for before it gives up on `accept`."""


def arm_in_view_test():
    """q_arm (7 rad) -> whether the scenario's camera sees the Baxter's lower forearm and
    hand whole (`BaxterGenerator.arm_in_view`), for `benchmark_tasks(accept=...)`."""
    return BaxterGenerator(DatasetConfig()).arm_in_view


def data_joint_box(
    generator: dict | None = None, scenario: str = "baxter"
) -> tuple[np.ndarray, np.ndarray]:
    """The box (lower, upper, rad) of driven-joint positions a data set covers, from its
    generator configuration (meta.json's `generator`, which checkpoints keep as
    `data_generator`); None: the default generator's (the joint limits less 0.5 rad)."""
    fields = {f.name for f in dc.fields(ArmMotionConfig)}
    motion = ArmMotionConfig(
        **{k: v for k, v in ((generator or {}).get("motion") or {}).items() if k in fields}
    )
    loaded = load_scenario(scenario)
    center = np.array([loaded.initial_positions.get(n, 0.0) for n in loaded.driver.joints])
    return arm_motion_bounds(motion, *baxter_arm_limits(scenario), center)


def data_visual_variant(generator: dict | None = None) -> str:
    """The visual variant a data set was rendered in, from its generator configuration (a
    checkpoint's `data_generator`; sets from before the option was added: 'primitive')."""
    return (generator or {}).get("visual_variant", DatasetConfig.visual_variant)


def baxter_arm_limits(scenario: str = "baxter") -> tuple[np.ndarray, np.ndarray]:
    """Position limits (rad) of the scenario's driven joints."""
    from pydrake.multibody.plant import MultibodyPlant

    from diagrams.sim.station import add_plant

    builder = DiagramBuilder()
    loaded = load_scenario(scenario)
    plant: MultibodyPlant = add_plant(builder, loaded)[0]
    return position_limits([plant.GetJointByName(name) for name in loaded.driver.joints])


def position_limits(joints) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) position limits (rad) of single-dof joints."""
    return (
        np.array([j.position_lower_limits()[0] for j in joints]),
        np.array([j.position_upper_limits()[0] for j in joints]),
    )


def prediction_horizon(generator: dict | None = None) -> float:
    """s between the two frames of a training pair (k / fps of the data's generator
    settings, a checkpoint's `data_generator`; None: the default generator's): the span
    over which a transition trained on that data predicts a constant control's effect."""
    default = DatasetConfig()
    generator = generator or {}
    return generator.get("k", default.k) / generator.get("fps", default.fps)
