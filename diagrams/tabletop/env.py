"""The IVG tabletop as an episodic environment over Drake diagrams (thesis 4.5.1-4.5.2).

`TabletopEnv(task)` owns the physics diagram (`make_tabletop_diagram`), its Simulator and,
with cameras on, the render diagram (`TabletopRenderer`). `reset(seed)` randomises the
scene as the thesis does: objects anywhere on the 30 x 60 cm work area (random yaw, apart
from each other), the TCP 10-20 cm above the table over the work area, pointing down at a
random yaw, fingers open. `step(action)` holds the 5-D action for one control period
(5 simulation steps of 10 ms) and returns the observation, the task's rewards, and
whether the episode ended. `diagrams.tabletop.gym` adapts it to `gymnasium`.

Observations (dict):
  images     uint8 (6, S, S): front-left then front-right RGB, channels first (cameras on)
  proprio    float32 (17): thesis Table 4.1 (see Proprioception)
  features   float32 (16 N): per object, position (3, m), quaternion wxyz (4), angular and
             linear velocity (6, rad/s and m/s), and its position relative to the TCP (3,
             m) -- thesis Table 4.2, for state-based agents (N objects, task order)
"""

from __future__ import annotations

import collections
import dataclasses as dc
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem

from diagrams.logs.encoders import NUMBERS, encode_raw_image, json_message, json_schema
from diagrams.logs.mcap_file import McapFile
from diagrams.logs.mcap_logging import git_commit
from diagrams.sim.station import make_station
from diagrams.tabletop.rewards import SceneState
from diagrams.tabletop.scene import (
    ARM_JOINTS,
    FINGER_JOINTS,
    OBJECT_HALF_HEIGHTS,
    TABLE_HEIGHT,
    EndEffectorVelocityCommand,
    GraspSensor,
    TabletopConfig,
    TabletopRenderer,
    gripper_down,
    solve_tcp_pose,
    tabletop_scenario,
    tcp_frame,
    tcp_yaw,
)
from diagrams.tabletop.tasks import (
    PROPRIO_NAMES,
    Proprioception,
    TabletopReward,
    TabletopTask,
    get_task,
)

FEATURES_PER_OBJECT = 16
CONTROLLER_DELAY = 1e-4
"""s between a controller's periodic update and the end-effector command's sampling of
its action (Drake evaluates simultaneous updates from the state before them)."""


def make_tabletop_diagram(
    config: TabletopConfig,
    task: TabletopTask,
    meshcat: Meshcat | None = None,
    controller: LeafSystem | None = None,
) -> Diagram:
    """The physics diagram of `task` (see diagrams.tabletop.scene). Exported ports: action (5) in
    (without a controller); rewards (M), terms, proprioception (17), grasp (1),
    grasped_body (1), body_poses, body_spatial_velocities out.

    `controller`, a system with an `action` (5) output updated once per control period at
    offset 0, is added as "controller" and drives the end-effector command, which then
    samples it CONTROLLER_DELAY later in the period; its observation inputs are left for
    TabletopEnv to feed."""
    scenario = tabletop_scenario(config, task.objects)
    scenario.cameras = {}
    builder = DiagramBuilder()
    station = builder.AddSystem(make_station(scenario, meshcat))
    plant = station.GetSubsystemByName("plant")
    robot = station.robot_name
    offset = 0.0 if controller is None else CONTROLLER_DELAY
    command = builder.AddSystem(EndEffectorVelocityCommand(plant, config, offset))
    command.set_name("end_effector_command")
    builder.Connect(
        station.GetOutputPort(f"{robot}.commanded_position"),
        command.GetInputPort("commanded_position"),
    )
    builder.Connect(command.get_output_port(), station.GetInputPort(f"{robot}.velocity_command"))
    inspector = station.GetSubsystemByName("scene_graph").model_inspector()
    objects = [int(plant.GetBodyByName(name).index()) for name in task.objects]
    grasp = builder.AddSystem(GraspSensor(plant, inspector, objects))
    grasp.set_name("grasp_sensor")
    builder.Connect(station.GetOutputPort("contact_results"), grasp.get_input_port())
    reward = builder.AddSystem(TabletopReward(plant, task))
    reward.set_name("reward")
    proprio = builder.AddSystem(Proprioception(plant))
    proprio.set_name("proprioception")
    for name in ("body_poses", "body_spatial_velocities"):
        builder.Connect(station.GetOutputPort(name), reward.GetInputPort(name))
        builder.ExportOutput(station.GetOutputPort(name), name)
    builder.Connect(grasp.GetOutputPort("grasp"), reward.GetInputPort("grasp"))
    builder.Connect(station.GetOutputPort("plant_state"), proprio.GetInputPort("state"))
    builder.Connect(grasp.GetOutputPort("grasp"), proprio.GetInputPort("grasp"))
    if controller is None:
        builder.ExportInput(command.GetInputPort("action"), "action")
    else:
        builder.AddSystem(controller).set_name("controller")
        builder.Connect(controller.GetOutputPort("action"), command.GetInputPort("action"))
    builder.ExportOutput(reward.GetOutputPort("rewards"), "rewards")
    builder.ExportOutput(reward.GetOutputPort("terms"), "terms")
    builder.ExportOutput(proprio.get_output_port(), "proprioception")
    builder.ExportOutput(grasp.GetOutputPort("grasp"), "grasp")
    builder.ExportOutput(grasp.GetOutputPort("grasped_body"), "grasped_body")
    diagram = builder.Build()
    diagram.set_name("tabletop")
    return diagram


@dc.dataclass
class TabletopState:
    """The true state a scripted controller may use (world frame, m and rad)."""

    tcp: np.ndarray
    tcp_yaw: float
    finger_opening: float
    """Mean opening of the two fingers from the centre plane (m); 0.0425 is fully open."""
    grasp: bool
    positions: dict[str, np.ndarray]
    yaws: dict[str, float]


@dc.dataclass
class StepResult:
    observation: dict
    rewards: np.ndarray
    """The task's reward channels (M); rewards[0] is the task's own."""
    terminated: bool
    """The simulation became unstable (see `failure`); the episode cannot go on."""
    truncated: bool
    """The episode reached its length."""
    terms: dict[str, float]
    failure: str | None = None


class TabletopEnv:
    """One tabletop task, episodic (see module doc). Not thread-safe; one per process."""

    def __init__(
        self,
        task: str | TabletopTask,
        config: TabletopConfig | None = None,
        cameras: bool = True,
        meshcat: Meshcat | None = None,
        controller: LeafSystem | None = None,
    ):
        self.task = get_task(task) if isinstance(task, str) else task
        self.config = config or TabletopConfig()
        self.diagram = make_tabletop_diagram(self.config, self.task, meshcat, controller)
        self.controller = controller
        self.last_action: np.ndarray | None = None
        self._observation: dict = {}
        station = self.diagram.GetSubsystemByName("station")
        self.plant = station.GetSubsystemByName("plant")
        self._driver = station.GetSubsystemByName("driver")
        self._command = self.diagram.GetSubsystemByName("end_effector_command")
        self._proprio_history: collections.deque = collections.deque(
            maxlen=self.task.proprio_delay + 1
        )
        self.simulator = Simulator(self.diagram)
        self.context = self.simulator.get_mutable_context()
        self._plant_context = self.plant.GetMyMutableContextFromRoot(self.context)
        self._tcp = tcp_frame(self.plant)
        self._bodies = {name: self.plant.GetBodyByName(name) for name in self.task.objects}
        self._fingers = [self.plant.GetJointByName(n).position_start() for n in FINGER_JOINTS]
        self.renderer = (
            TabletopRenderer(self.config, self.task.objects, self.plant, self.task.colour_switch)
            if cameras
            else None
        )
        self._ports = {
            name: self.diagram.GetOutputPort(name)
            for name in ("rewards", "terms", "proprioception", "grasp")
        }
        self.term_names = self.diagram.GetSubsystemByName("reward").term_names
        self.rng = np.random.default_rng()
        self.steps = 0
        self._red_looks_blue = False
        self._needs_reset = True

    # ------------------------------------------------------------------ episodes

    def reset(self, seed: int | None = None) -> dict:
        """Starts an episode in a random scene (seeded by `seed` where given)."""
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        self.diagram.SetDefaultContext(self.context)
        self.context.SetTime(0.0)
        self._place_objects()
        self._place_hand()
        self._proprio_history.clear()
        self.simulator.Initialize()
        self.steps = 0
        self._red_looks_blue = self._colour_draw()
        self._needs_reset = False
        return self._observe()

    def step(self, action=None) -> StepResult:
        """Holds `action` (5, each in [-1, 1]) for one control period; with a controller
        in the diagram (no `action`), feeds it the last observation (each of its input
        ports named like an observation entry, images flattened) and lets it act; its
        action is then in `last_action`."""
        if self._needs_reset:
            raise RuntimeError("call reset() before step(): the episode has ended or not begun")
        if self.controller is None:
            action = check_action(action)
            self.diagram.GetInputPort("action").FixValue(self.context, action)
        elif action is not None:
            raise ValueError("this environment's controller acts; step() takes no action")
        else:
            self._feed_controller()
        failure = None
        try:
            # To an exact multiple of the period, as Drake times the periodic events: the
            # action and the proprioception samples then belong to this step's start.
            period = self.config.control_period
            self.simulator.AdvanceTo((round(self.context.get_time() / period) + 1) * period)
            failure = self._instability()
        except RuntimeError as error:  # e.g. the contact solver fails to converge
            failure = f"simulation failed: {error}"
        if self.controller is not None:
            self.last_action = self.controller.GetOutputPort("action").Eval(
                self.controller.GetMyContextFromRoot(self.context)
            )
        self.steps += 1
        if self.task.colour_switch and self.steps % 2 == 0:
            self._red_looks_blue = self._colour_draw()
        truncated = self.steps >= self.config.episode_steps
        self._needs_reset = truncated or failure is not None
        if failure is not None:
            return StepResult(
                self._observe(render=False),
                np.zeros(len(self.task.channels)),
                True,
                truncated,
                dict.fromkeys(self.term_names, 0.0),
                failure,
            )
        terms = dict(zip(self.term_names, self._ports["terms"].Eval(self.context), strict=True))
        rewards = np.array(self._ports["rewards"].Eval(self.context))
        return StepResult(self._observe(), rewards, False, truncated, terms)

    def _feed_controller(self) -> None:
        context = self.controller.GetMyMutableContextFromRoot(self.context)
        for k in range(self.controller.num_input_ports()):
            port = self.controller.get_input_port(k)
            if port.get_name() not in self._observation:
                raise ValueError(
                    f"the controller's input {port.get_name()!r} is not an observation "
                    f"({', '.join(self._observation)})"
                )
            port.FixValue(context, np.ravel(self._observation[port.get_name()]))

    # ------------------------------------------------------------------ observations

    def _observe(self, render: bool = True) -> dict:
        """The observation after a reset or a step (called once each: it advances the
        proprioception delay line)."""
        current = np.asarray(self._ports["proprioception"].Eval(self.context), np.float32)
        if not self._proprio_history:  # a new episode: the past looks like the present
            self._proprio_history.extend([current] * self._proprio_history.maxlen)
        else:
            self._proprio_history.append(current)
        observation = {
            "proprio": self._proprio_history[0],
            "features": self.object_features(),
        }
        if self.renderer is not None:
            if render:
                images = self.render()
                observation["images"] = np.concatenate(
                    [np.moveaxis(image, -1, 0) for image in images]
                )
            else:
                size = self.config.image_size
                observation["images"] = np.zeros((6, size, size), np.uint8)
        self._observation = observation
        return observation

    def render(self) -> np.ndarray:
        """The camera images, (2, S, S, 3) uint8: front-left, front-right."""
        if self.renderer is None:
            raise RuntimeError("this environment was made with cameras=False")
        return self.renderer.render(
            self.plant.GetPositions(self._plant_context), self._red_looks_blue
        )

    def object_features(self) -> np.ndarray:
        tcp = self._tcp.CalcPoseInWorld(self._plant_context).translation()
        features = []
        for body in self._bodies.values():
            X = self.plant.EvalBodyPoseInWorld(self._plant_context, body)
            V = self.plant.EvalBodySpatialVelocityInWorld(self._plant_context, body)
            q = X.rotation().ToQuaternion()
            features += [
                X.translation(),
                [q.w(), q.x(), q.y(), q.z()],
                V.rotational(),
                V.translational(),
                X.translation() - tcp,
            ]
        return np.concatenate(features).astype(np.float32)

    def true_state(self) -> TabletopState:
        X_WT = self._tcp.CalcPoseInWorld(self._plant_context)
        poses = {
            n: self.plant.EvalBodyPoseInWorld(self._plant_context, b)
            for n, b in self._bodies.items()
        }
        return TabletopState(
            tcp=X_WT.translation(),
            tcp_yaw=tcp_yaw(X_WT.rotation()),
            finger_opening=float(
                self.plant.GetPositions(self._plant_context)[self._fingers].mean()
            ),
            grasp=bool(self._ports["grasp"].Eval(self.context)[0] > 0.5),
            positions={n: X.translation() for n, X in poses.items()},
            yaws={n: RollPitchYaw(X.rotation()).yaw_angle() for n, X in poses.items()},
        )

    def scene_state(self) -> SceneState:
        """What the rewards see now."""
        reward = self.diagram.GetSubsystemByName("reward")
        return reward.scene_state(reward.GetMyContextFromRoot(self.context))

    # ------------------------------------------------------------------ internals

    def _place_objects(self) -> None:
        center = np.array(self.config.work_area_center)
        half = np.array(self.config.work_area_size) / 2
        placed: list[np.ndarray] = []
        for name, body in self._bodies.items():
            margin = OBJECT_HALF_HEIGHTS[name]
            for _ in range(1000):
                xy = self.rng.uniform(center - half + margin, center + half - margin)
                if all(
                    np.linalg.norm(xy - other) >= self.config.object_separation for other in placed
                ):
                    break
            else:
                raise RuntimeError("cannot place the objects apart: the work area is too small")
            placed.append(xy)
            z = TABLE_HEIGHT + OBJECT_HALF_HEIGHTS[name]
            yaw = self.rng.uniform(-np.pi, np.pi)
            X = RigidTransform(RollPitchYaw(0, 0, yaw), [xy[0], xy[1], z])
            self.plant.SetFreeBodyPose(self._plant_context, body, X)

    def _place_hand(self) -> None:
        center = np.array(self.config.work_area_center)
        half = np.array(self.config.work_area_size) / 2
        for _ in range(20):
            xy = self.rng.uniform(center - half, center + half)
            z = TABLE_HEIGHT + self.rng.uniform(*self.config.hand_height)
            yaw = self.rng.uniform(-np.pi / 4, np.pi / 4)
            X_WT = RigidTransform(gripper_down(np.pi + yaw), [xy[0], xy[1], z])
            q_arm = solve_tcp_pose(self.plant, self._plant_context, X_WT)
            if q_arm is not None:
                break
        else:
            raise RuntimeError("no IK solution for the initial hand pose in 20 tries")
        arm = [self.plant.GetJointByName(n) for n in ARM_JOINTS]
        for joint, value in zip(arm, q_arm, strict=True):
            joint.set_angle(self._plant_context, value)
        open_width = [
            j.position_upper_limits()[0] for j in map(self.plant.GetJointByName, FINGER_JOINTS)
        ]
        for name, value in zip(FINGER_JOINTS, open_width, strict=True):
            self.plant.GetJointByName(name).set_translation(self._plant_context, value)
        driver_context = self._driver.GetMyMutableContextFromRoot(self.context)
        self._driver.set_commanded_positions(driver_context, np.concatenate([q_arm, open_width]))

    def _colour_draw(self) -> bool:
        return bool(self.task.colour_switch and self.rng.uniform() < 0.5)

    def _instability(self) -> str | None:
        x = self.plant.GetPositionsAndVelocities(self._plant_context)
        if not np.all(np.isfinite(x)):
            return "simulation unstable: non-finite state"
        for name, body in self._bodies.items():
            V = self.plant.EvalBodySpatialVelocityInWorld(self._plant_context, body)
            speed = float(np.linalg.norm(V.translational()))
            if speed > self.config.max_object_speed:
                return f"simulation unstable: {name} moves at {speed:.3g} m/s"
        return None


def check_action(action) -> np.ndarray:
    """The action as a float array (5,), or a ValueError saying what is wrong with it."""
    action = np.asarray(action, dtype=float)
    if action.shape != (5,):
        raise ValueError(
            f"an action has 5 entries (dx, dy, dz, gripper, wrist), not shape {action.shape}"
        )
    if not np.all(np.isfinite(action)):
        raise ValueError(f"the action has non-finite entries: {action}")
    if np.any(np.abs(action) > 1.0 + 1e-6):
        raise ValueError(f"every action entry must be in [-1, 1]: {action}")
    return np.clip(action, -1.0, 1.0)


ACTION_NAMES = ("dx", "dy", "dz", "gripper", "wrist")
"""The tabletop's 5 actions: TCP velocity along world x, y, z, gripper, wrist yaw rate."""


class EpisodeRecorder:
    """Writes episodes to an MCAP file: per control step the camera images
    (/camera_left/color, /camera_right/color as foxglove.RawImage), and JSON messages
    /tabletop/proprio, /tabletop/action, /tabletop/reward (channels and every term),
    /tabletop/objects (object positions); log time = episode index x 1000 s + sim time."""

    def __init__(self, path: str | Path, env: TabletopEnv):
        from foxglove_schemas_protobuf.RawImage_pb2 import RawImage

        self.env = env
        self.log = McapFile(path)
        self.log.add_metadata(
            "tabletop",
            {
                "task": env.task.name,
                "config": str(dc.asdict(env.config)),
                "git_commit": git_commit(),
            },
        )
        self._images = {}
        if env.renderer is not None:
            for name in env.renderer.cameras:
                self._images[name] = self.log.protobuf_channel(f"/{name}/color", RawImage)
        number = {"type": ["number", "null"]}
        numbers = {"type": "object", "additionalProperties": number}
        self._proprio = self.log.json_channel(
            "/tabletop/proprio",
            json_schema("tabletop.Proprio", {name: number for name in PROPRIO_NAMES}),
        )
        self._action = self.log.json_channel(
            "/tabletop/action",
            json_schema("tabletop.Action", {name: number for name in ACTION_NAMES}),
        )
        self._reward = self.log.json_channel(
            "/tabletop/reward",
            json_schema(
                "tabletop.Reward",
                {
                    "episode": {"type": "integer"},
                    "step": {"type": "integer"},
                    "rewards": numbers,
                    "terms": numbers,
                    "failure": {"type": ["string", "null"]},
                },
            ),
        )
        self._objects = self.log.json_channel(
            "/tabletop/objects",
            {"title": "tabletop.Objects", "type": "object", "additionalProperties": NUMBERS},
        )
        self.episode = -1

    def begin_episode(self) -> None:
        self.episode += 1

    def record(
        self, observation: dict, action: np.ndarray | None, result: StepResult | None
    ) -> None:
        t_ns = int((self.episode * 1000.0 + self.env.context.get_time()) * 1e9)
        if "images" in observation:
            for k, (name, channel) in enumerate(self._images.items()):
                image = np.moveaxis(observation["images"][3 * k : 3 * k + 3], 0, -1)
                self.log.write(channel, t_ns, encode_raw_image(image, "rgb8", name, t_ns))
        proprio = dict(zip(PROPRIO_NAMES, map(float, observation["proprio"]), strict=True))
        self.log.write(self._proprio, t_ns, json_message(proprio))
        state = self.env.true_state()
        objects = {n: [float(v) for v in p] for n, p in state.positions.items()}
        self.log.write(self._objects, t_ns, json_message(objects))
        if action is not None and result is not None:
            self.log.write(
                self._action,
                t_ns,
                json_message(dict(zip(ACTION_NAMES, map(float, action), strict=True))),
            )
            reward = {
                "episode": self.episode,
                "step": self.env.steps,
                "rewards": dict(
                    zip(self.env.task.channels, map(float, result.rewards), strict=True)
                ),
                "terms": result.terms,
                "failure": result.failure,
            }
            self.log.write(self._reward, t_ns, json_message(reward))

    def close(self) -> Path:
        return self.log.close()
