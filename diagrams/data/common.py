"""What the data-set generators share: the data set's configuration, the per-sequence
random streams and splits, and the render scene (ground truth: `diagrams.data.format`,
`diagrams.sim.ground_truth`).

Physics and rendering live in separate diagrams: a renderer in the physics diagram slows
the physics even when nothing is rendered, so each frame's positions are copied into a
kinematic render diagram that draws depth and per-body labels only.
"""

from __future__ import annotations

import copy
import dataclasses as dc

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import (
    MultibodyPlant,
)
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import CameraConfig

from diagrams.data.format import (
    FORMAT_VERSION,
    DatasetError,
    DatasetMeta,
)
from diagrams.sim.ground_truth import poses_in_camera
from diagrams.sim.scenarios import VISUAL_VARIANTS
from diagrams.sim.station import (
    add_rgbd_camera,
    assign_render_labels,
    camera_info,
)

DATA_SCENARIOS = ("baxter", "boxes_single", "boxes_multiple", "cartpole")
SPLIT_FRACTIONS = {"train": 0.8, "val": 0.1, "test": 0.1}


@dc.dataclass
class ArmMotionConfig:
    """Right-arm motions of the Baxter data (thesis 3.5.1 and the authors' babbling)."""

    kind: str = "thesis"
    """'thesis': segments alternate at random between whole-arm motions to random
    reachable end-effector targets (via IK) and single-joint perturbations;
    'babbling': piecewise-constant velocities on 1..max_joints random joints."""
    speed_range: tuple[float, float] = (0.5, 1.5)  # rad/s
    hold_range: tuple[float, float] = (0.5, 1.5)  # s each segment lasts
    max_joints: int = 4
    limit_margin: float = 0.5  # rad kept clear of each joint limit
    joint_range: float | None = None
    """rad: if set, every joint also stays within this of its position in the scenario's
    `initial_positions` (a workspace in front of the camera); None: the limits alone."""
    in_view: bool = False
    """Sample the sequences' starting configurations and the whole-arm motions' targets
    where the camera sees the arm's last two links whole (thesis 3.5.1: "configurations
    sampled to be within the viewpoint of the camera"; `BaxterGenerator.arm_in_view`)."""
    joint_weights: tuple[float, ...] | None = None
    """How often each arm joint is the one a single-joint segment moves (relative weights,
    one per joint; the thesis's real data had more of the lower joints); None: all
    alike."""
    target_speed: float = 1.0  # rad/s, the fastest joint of a whole-arm motion
    target_gain: float = 3.0  # 1/s, proportional approach to the IK solution
    max_target_time: float = 3.0  # s before a whole-arm motion gives up


@dc.dataclass
class DatasetConfig:
    scenario: str = "baxter"
    """'baxter', 'boxes_single' (one box, constant size), 'boxes_multiple' (1-3 boxes) or
    'cartpole' (short sequences of the cart-pole at its 0.02 s step: fps is ignored)."""
    frames_per_sequence: int = 150
    fps: float = 30.0
    k: int = 2
    dynamics: str = "kinematic"
    """Baxter only: 'kinematic' (the arm follows the commands exactly, as the thesis's
    simulator) or 'physics' (the PD-driven station under gravity)."""
    seed: int = 0
    motion: ArmMotionConfig = dc.field(default_factory=ArmMotionConfig)
    visual_variant: str = "primitive"
    """Baxter only: the scenario's visual variant (`VISUAL_VARIANTS`) the frames are
    rendered in: 'primitive' (cylinders and boxes) or 'realistic' (robosuite's meshes)."""
    upright_fraction: float = 0.15
    """Cart-pole only: the share of sequences that start near upright (thesis: "we also
    added a few samples showing the cart being balanced")."""
    upright_forces: str = "lqr"
    """Cart-pole only, the near-upright sequences' forces: 'lqr' (balanced by an LQR on the
    true model, with noise on its force) or 'random' (the other sequences' random forces:
    the pole falls uncorrected, so a model can see the instability)."""
    upright_spread: tuple[float, float, float, float] = (0.2, 0.15, 0.2, 0.3)
    """Cart-pole only: standard deviations of the near-upright start about upright, in
    (x m, θ rad, ẋ m/s, θ̇ rad/s)."""
    clutter: int = 0
    """Baxter only: up to this many of the `CLUTTER_MODEL`'s objects in view per sequence
    (0, 1, ... as many, equally often; static, between the camera and the arm, labelled
    background), so that a model learns that objects it has not seen are not the arm."""
    camera_shift: float = 0.0
    """Baxter only, m: each sequence's camera moved by up to this along each world axis
    (uniform), so that a model sees the arm from more than one place."""
    camera_turn_deg: float = 0.0
    """Baxter only, deg: and turned about its position by up to this in each of roll,
    pitch and yaw (uniform, world axes)."""
    camera_fraction: float = 1.0
    """Baxter only: the fraction of sequences whose camera is moved and turned as above
    (drawn per sequence); the others see from the config's camera, so that a model keeps
    the nominal view's precision."""
    push_force: tuple[float, float] = (0.2, 0.6)
    """Boxes only, N: the range of the constant force on the ball (drawn per sequence,
    uniform), directed at the target box. The default moves the scene about as much as
    the thesis's (No-Motion ≈ 25 cm² over 0.15 s; 3-8 N gave 357 cm²)."""

    def validate(self) -> None:
        if self.scenario not in DATA_SCENARIOS:
            raise DatasetError(f"scenario must be one of {DATA_SCENARIOS}, not {self.scenario!r}")
        if self.dynamics not in ("kinematic", "physics"):
            raise DatasetError(f"dynamics must be kinematic or physics, not {self.dynamics!r}")
        if self.motion.kind not in ("thesis", "babbling"):
            raise DatasetError(f"motion kind must be thesis or babbling, not {self.motion.kind!r}")
        if self.visual_variant not in VISUAL_VARIANTS:
            raise DatasetError(
                f"visual_variant must be one of {VISUAL_VARIANTS}, not {self.visual_variant!r}"
            )
        if self.visual_variant != "primitive" and self.scenario != "baxter":
            raise DatasetError(
                f"visual_variant applies to the baxter scenario, not {self.scenario}"
            )
        if self.motion.joint_range is not None and not self.motion.joint_range > 0:
            raise DatasetError(f"joint_range must be positive, not {self.motion.joint_range}")
        weights = self.motion.joint_weights
        if weights is not None and self.motion.kind != "thesis":
            raise DatasetError("joint_weights apply to the thesis's motions (single joints)")
        if weights is not None and (
            len(weights) != 7
            or not all(np.isfinite(w) and w >= 0 for w in weights)
            or sum(weights) <= 0
        ):
            raise DatasetError(
                f"joint_weights must be 7 finite weights >= 0, not all 0, not {weights}"
            )
        if not 1 <= self.k < self.frames_per_sequence:
            raise DatasetError("k must be at least 1 and below frames_per_sequence")
        if not 0.0 <= self.upright_fraction <= 1.0:
            raise DatasetError(f"upright_fraction must be in [0, 1], not {self.upright_fraction}")
        if self.upright_forces not in ("lqr", "random"):
            raise DatasetError(f"upright_forces must be lqr or random, not {self.upright_forces!r}")
        if not 0 <= self.clutter <= len(CLUTTER_OBJECTS):
            raise DatasetError(
                f"clutter must be in [0, {len(CLUTTER_OBJECTS)}], not {self.clutter}"
            )
        if self.clutter and self.scenario != "baxter":
            raise DatasetError(f"clutter applies to the baxter scenario, not {self.scenario}")
        if not (self.camera_shift >= 0 and 0 <= self.camera_turn_deg <= 45):
            raise DatasetError(
                f"camera_shift must be >= 0 m and camera_turn_deg in [0, 45], not "
                f"{self.camera_shift} and {self.camera_turn_deg}"
            )
        if not 0 <= self.camera_fraction <= 1:
            raise DatasetError(f"camera_fraction must be in [0, 1], not {self.camera_fraction}")
        if (self.camera_shift or self.camera_turn_deg) and self.scenario != "baxter":
            raise DatasetError(
                f"camera_shift and camera_turn_deg apply to the baxter scenario, not "
                f"{self.scenario}"
            )
        low, high = self.push_force
        if not (np.isfinite(low) and np.isfinite(high) and 0 < low <= high):
            raise DatasetError(f"push_force must be 0 < low <= high N, not {self.push_force}")
        if len(self.upright_spread) != 4 or min(self.upright_spread) < 0:
            raise DatasetError(
                f"upright_spread must be 4 non-negative values (x, θ, ẋ, θ̇), not "
                f"{self.upright_spread}"
            )


def sequence_rng(seed: int, index: int, stream: int = 0) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([seed, index, stream]))


def split_of(seed: int, index: int) -> str:
    """train / val / test of a sequence, stable whatever the number of sequences."""
    u = sequence_rng(seed, index, stream=1).uniform()
    return "train" if u < SPLIT_FRACTIONS["train"] else "val" if u < 0.9 else "test"


# --------------------------------------------------------------------------- rendering


class RenderScene:
    """A kinematic diagram (plant, scene graph, one camera) that renders depth and
    per-body labels for given plant positions."""

    def __init__(
        self, builder: DiagramBuilder, plant: MultibodyPlant, scene_graph, camera: CameraConfig
    ):
        assign_render_labels(plant, scene_graph, np.arange(plant.num_bodies()))
        config = copy.copy(camera)
        config.rgb = False
        self._sensor = add_rgbd_camera(builder, plant, scene_graph, "camera", config)
        self.info = camera_info(config)
        self.plant = plant
        self.diagram = builder.Build()
        self.context = self.diagram.CreateDefaultContext()
        self.default_camera = RigidTransform(  # a copy: GetX_PB refers into the context
            self._sensor.GetX_PB(self._sensor.GetMyContextFromRoot(self.context))
        )
        """X_PC, the camera's pose in its parent frame as the config places it."""
        self._plant_context = plant.GetMyMutableContextFromRoot(self.context)
        self._depth = self.diagram.GetOutputPort("camera.depth_image")
        self._bodies = self.diagram.GetOutputPort("camera.label_image")
        self._X_WC = self.diagram.GetOutputPort("camera.X_WC")
        self._poses = plant.get_body_poses_output_port()

    def camera_pose(self) -> RigidTransform:
        """X_WC, the camera's pose in the world."""
        return self._X_WC.Eval(self.context)

    def place_camera(self, X_PC: RigidTransform) -> None:
        """Puts the camera at X_PC in its parent frame, for the renders that follow."""
        self._sensor.SetX_PB(self._sensor.GetMyMutableContextFromRoot(self.context), X_PC)

    def render(self, positions: np.ndarray):
        """(depth (H, W) float32 m, bodies (H, W) uint8, X_CB (B, 4, 4))."""
        self.plant.SetPositions(self._plant_context, positions)
        depth = np.array(self._depth.Eval(self.context).data[..., 0])
        bodies = np.array(self._bodies.Eval(self.context).data[..., 0]).astype(np.uint8)
        X_CB = poses_in_camera(self._X_WC.Eval(self.context), self._poses.Eval(self._plant_context))
        return depth, bodies, X_CB


def body_names(plant: MultibodyPlant) -> list[str]:
    return [
        plant.get_body(BodyIndex(i)).scoped_name().get_full() for i in range(plant.num_bodies())
    ]


# --------------------------------------------------------------------------- Baxter


CLUTTER_MODEL = "package://structdyn/objects/clutter.sdf"
CLUTTER_OBJECTS = ("cube", "bar", "slab", "post", "can", "ball")
"""The clutter model's bodies (free, visual only)."""
CLUTTER_SPAN = (0.1, 0.7)
"""Where a clutter object goes on the way from an arm body to the camera (fractions)."""
CLUTTER_SPREAD = 0.08
"""m, standard deviation of a clutter object's offset across that line of sight."""
CLUTTER_PARKED = (0.0, 0.0, -20.0)
"""m, world: where unused clutter waits, below the floor and out of view."""


def parked_pose(i: int) -> RigidTransform:
    return RigidTransform(np.array(CLUTTER_PARKED) + [0.5 * i, 0.0, 0.0])


# --------------------------------------------------------------------------- boxes


# --------------------------------------------------------------------------- data sets


# --------------------------------------------------------------------------- cart-pole


def dataset_meta(config, kind, info, joints, controls, bodies, labels) -> DatasetMeta:
    labels = [int(x) for x in labels]
    return DatasetMeta(
        format_version=FORMAT_VERSION,
        kind=kind,
        generator=dc.asdict(config),
        seed=config.seed,
        fps=config.fps,
        k=config.k,
        width=info.width(),
        height=info.height(),
        intrinsics=dict(
            fx=info.focal_x(), fy=info.focal_y(), cx=info.center_x(), cy=info.center_y()
        ),
        joint_names=joints,
        control_names=controls,
        body_names=bodies,
        body_labels=labels,
        label_names={
            str(k): [b for b, label in zip(bodies, labels, strict=True) if label == k]
            for k in range(max(labels) + 1)
        },
    )
