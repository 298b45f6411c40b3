#!/usr/bin/env python3
"""Benchmarks, measured side by side in one run (`make bench`).

Prints: the visuomotor networks' time per call in eval mode and as the systems run them
(`networks.for_inference`), depth+label render time per 320x240 frame for each visual
variant (and the ratio to the primitive one), the realistic meshes' silhouette agreement
with the undecimated meshes, and the Baxter station's real-time factor plain, with the
30 Hz camera, and with MCAP logging (and the log's MB per simulated second),
data-generation throughput with one and two worker processes, the visuomotor control
loop's rate for pose-space control (SE3-Pose-Nets, Algorithm 2) against
observation-space control (SE3-Nets, Algorithm 1), the Sawyer tabletop's environment
steps per second (and x real time) without cameras, with both 64x64 cameras, and with
two environment processes, the cart-pole MPPI's command rate with the simulator and its
exact batched step against Dynamics-Nets' transitions, and the IVG learner's updates per
second (paper and cpu configurations, and what each reduction buys) and its actors'
environment steps per second.
`--sections` picks some of them.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.sensors import ImageDepth32F, ImageLabel16I

from diagrams.cli import positive_float, positive_int, script_parser
from diagrams.data.common import DatasetConfig
from diagrams.data.generation import generate_dataset
from diagrams.logs.mcap_logging import add_mcap_logger
from diagrams.sim.motions import SinusoidalJointVelocity
from diagrams.sim.scenarios import load_scenario
from diagrams.sim.station import make_station
from learned_systems.common.presets import preset

MODES = {
    "plain": "no camera, no logging",
    "camera": "camera depth+label at 30 Hz",
    "log": "MCAP logging, the default topics, 30 Hz",
    "log_clouds": "MCAP logging with /camera0/points too",
}
VARIANTS = [("primitive", 0.9), ("realistic", 0.9), ("realistic", 0.97), ("realistic", 0.0)]


def render_times(variant: str, decimation: float, frames: int) -> tuple[float, np.ndarray]:
    """Median seconds per depth+label render over `frames` arm poses, and the last mask."""
    scenario = load_scenario("baxter")
    scenario.visual_variant, scenario.mesh_decimation = variant, decimation
    station = make_station(scenario)
    context = station.CreateDefaultContext()
    plant = station.GetSubsystemByName("plant")
    plant_context = plant.GetMyMutableContextFromRoot(context)
    depth = station.GetOutputPort("camera0.depth_image")
    label = station.GetOutputPort("camera0.label_image")
    depth.Eval(context)  # the first render sets up the renderer
    rng = np.random.default_rng(0)
    arm = [plant.GetJointByName(f"right_{j}") for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")]
    times = []
    for _ in range(frames):
        for joint in arm:
            joint.set_angle(plant_context, joint.get_angle(plant_context) + rng.normal(0, 0.02))
        start = time.perf_counter()
        depth.Eval(context)
        mask = label.Eval(context).data.squeeze() > 0
        times.append(time.perf_counter() - start)
    # the last pose is the same for every variant (same seed), so masks compare
    return float(np.median(times)), mask


class CameraSampler(LeafSystem):
    """Pulls depth and label images at `rate` Hz, as a data recorder would."""

    def __init__(self, width: int, height: int, rate: float):
        super().__init__()
        self._depth = self.DeclareAbstractInputPort(
            "depth", AbstractValue.Make(ImageDepth32F(width, height))
        )
        self._label = self.DeclareAbstractInputPort(
            "label", AbstractValue.Make(ImageLabel16I(width, height))
        )
        self.DeclarePeriodicPublishEvent(1.0 / rate, 0.0, self._sample)

    def _sample(self, context):
        self._depth.Eval(context)
        self._label.Eval(context)


def real_time_factor(mode: str, duration: float, log_dir: Path) -> tuple[float, float]:
    """Real-time factor of the Baxter station with `mode` 'plain', 'camera' (depth and
    label at 30 Hz), 'log' (the default MCAP topics at 30 Hz) or 'log_clouds' (those and
    the organized cloud), and MB written per simulated second."""
    builder = DiagramBuilder()
    scenario = load_scenario("baxter")
    station = builder.AddSystem(make_station(scenario))
    motion = builder.AddSystem(SinusoidalJointVelocity(np.full(7, 0.3)))
    builder.Connect(motion.get_output_port(), station.GetInputPort("baxter.velocity_command"))
    logger = None
    if mode == "camera":
        sampler = builder.AddSystem(CameraSampler(320, 240, 30.0))
        builder.Connect(station.GetOutputPort("camera0.depth_image"), sampler.get_input_port(0))
        builder.Connect(station.GetOutputPort("camera0.label_image"), sampler.get_input_port(1))
    elif mode.startswith("log"):
        logger = add_mcap_logger(
            builder, station, log_dir / f"{mode}.mcap", scenario, point_clouds=mode == "log_clouds"
        )
    simulator = Simulator(builder.Build())
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(duration)
    size = logger.log.close().stat().st_size / 1e6 if logger else 0.0
    return duration / (time.perf_counter() - start), size / duration


def generation_rate(scenario: str, frames: int, workers: int) -> float:
    """Frames per second generating a fresh data set of `frames` 320x240 frames."""
    config = DatasetConfig(
        scenario=scenario, frames_per_sequence=30 if "boxes" in scenario else 150
    )
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        meta = generate_dataset(config, out, frames, workers=workers, progress=False)
        return meta.num_frames / (time.perf_counter() - start)


def untrained_network(model: str, preset_name: str, size: tuple[int, int], **changes):
    """(network, train config, model config): `model` of the size of the preset
    `preset_name` at input `size` (h, w), with `changes` to the preset, its initial
    weights drawn from seed 0 (a step's time does not depend on them, but their commands
    drive the arm, and so every run times the same motions)."""

    import torch

    from learned_systems.flow.networks import make_model
    from learned_systems.flow.training import PRESETS, model_config

    names = [f"joint{i}" for i in range(7)]
    meta = SimpleNamespace(control_names=names, joint_names=names)
    config = preset(PRESETS, preset_name, model=model, resolution=size, **changes)
    network_config = model_config(config, meta)
    torch.manual_seed(0)
    return make_model(model, network_config), config, network_config


def inference_times(rounds: int, calls: int) -> dict[str, list[float]]:
    """ms per call, the median of `calls` calls in each of `rounds` rounds, with one torch
    thread, of the visuomotor loop's two network steps at the shipped SE3-Pose-Net's input
    size: its encoder (poses and masks of one cloud) and Algorithm 1's SE3-Net (the `cpu`
    size folded as the shipped model is, untrained; its encoder and its decoder on a batch
    of 8 controls, `servo.cloud_predictor`), each run as the network in eval mode and as
    the systems' copy (`networks.for_inference`); the four take turns within each round."""
    import torch

    from learned_systems.common.checkpoints import load_flow_model
    from learned_systems.flow.networks import for_inference
    from learned_systems.visuomotor.loop import SHIPPED_CHECKPOINT

    model, shipped = load_flow_model(SHIPPED_CHECKPOINT, "se3posenet")
    size = tuple(shipped["train_config"]["resolution"])
    fold = shipped["model_config"].get("input_fold", 1)
    se3net = untrained_network("se3net", "cpu", size, input_fold=fold)[0].eval()
    cloud = torch.rand(1, 3, *size) + torch.tensor([-0.5, -0.5, 1.0])[:, None, None]
    controls = torch.randn(8, 7)

    def encode(encoder):
        poses, features = encoder.poses_alone(cloud)
        return poses, encoder.masks_of(features, size, upsample=False)

    def algorithm_1(net):
        return net.motion(cloud, net.encoder(cloud), controls)["flow"]

    fast_encoder, fast_se3net = for_inference(model.encoder), for_inference(se3net)
    steps = {
        "SE3-Pose-Net encoder, eval mode": lambda: encode(model.encoder),
        "SE3-Pose-Net encoder, for_inference": lambda: encode(fast_encoder),
        "SE3-Net, batch of 8 (Algorithm 1), eval mode": lambda: algorithm_1(se3net),
        "SE3-Net, batch of 8 (Algorithm 1), for_inference": lambda: algorithm_1(fast_se3net),
    }
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    times = {key: [] for key in steps}
    with torch.inference_mode():
        for _ in range(rounds):
            for key, step in steps.items():
                times[key].append(1000.0 / calls_per_second(step, calls))
    torch.set_num_threads(previous)
    return times


def servo_rates(
    steps: int,
    work: Path,
    threads: int,
    rounds: int,
    resolution: tuple[int, int] | None = None,
    mask_stride: int | None = None,
    input_fold: int = 1,
) -> dict[str, list[dict]]:
    """Per controller, one summary per round: the closed loop's control steps per wall
    second (physics included) and the perception + control milliseconds per step (render,
    network, control law), with `threads` torch threads. The controllers take turns within
    each of `rounds` rounds, so a slow spell of the machine falls on all of them alike. gn,
    gn_centroids (the centroid space, which also decodes the masks every step) and bp use
    the shipped SE3-Pose-Net; obs an SE3-Net of the `cpu` size at the same input size with
    untrained weights (the time does not depend on the weights), folding its input as the
    SE3-Pose-Net does (`ModelConfig.input_fold`), whose perception + control
    includes the simulator's data association (`association_ms` of it); the `_pipelined`
    loops run their networks beside the simulator (`ServoLoop(pipelined=True)`), and their
    perception + control is the time the simulator waited for them. With a network
    `resolution` (h, w), the SE3-Pose-Net is untrained too, of the shipped size
    (`cpu_servo`, with its mask stride unless `mask_stride` says another, and both
    networks folding their input by `input_fold`; the SE3-Net's masks stay at its grid).
    The loops' camera renders at the networks' input size
    (`ServoLoop(render_at_model_size=True)`: the 320×240 camera's rays at (h, w))."""

    import torch

    from learned_systems.common.checkpoints import load_flow_model, save_flow_model
    from learned_systems.visuomotor.loop import SHIPPED_CHECKPOINT, ServoLoop
    from learned_systems.visuomotor.servo import ServoConfig
    from learned_systems.visuomotor.tasks import benchmark_tasks, data_joint_box

    shipped = load_flow_model(SHIPPED_CHECKPOINT)[1]
    size = resolution or tuple(shipped["train_config"]["resolution"])

    def untrained(model: str, preset: str, **changes) -> Path:
        """A checkpoint of `untrained_network`'s weights."""
        network, config, network_config = untrained_network(model, preset, size, **changes)
        path = work / f"{model}_{preset}_{size[0]}x{size[1]}_untrained.pt"
        save_flow_model(path, network, None, 0, config, network_config)
        return path

    if resolution is None:
        input_fold = shipped["model_config"].get("input_fold", 1)
    se3net = untrained("se3net", "cpu", input_fold=input_fold)
    pose_net = (
        SHIPPED_CHECKPOINT
        if resolution is None
        else untrained(
            "se3posenet",
            "cpu_servo",
            mask_stride=mask_stride or shipped["model_config"].get("mask_stride", 1),
            input_fold=input_fold,
        )
    )
    (task,) = benchmark_tasks(1, seed=0, box=data_joint_box(shipped.get("data_generator")))
    previous = torch.get_num_threads()
    torch.set_num_threads(threads)
    centroids = ServoConfig(space="centroids", speed="step")
    loops = {}
    for key, controller, checkpoint, servo_config, pipelined in [
        ("oracle", "oracle", None, None, False),
        ("gn", "gn", pose_net, None, False),
        ("gn_centroids", "gn", pose_net, centroids, False),
        ("bp", "bp", pose_net, None, False),
        ("obs", "obs", se3net, None, False),
        ("gn_centroids_pipelined", "gn", pose_net, centroids, True),
        ("obs_pipelined", "obs", se3net, None, True),
    ]:
        loops[key] = ServoLoop(controller, checkpoint, config=servo_config, pipelined=pipelined)
        loops[key].run(task, 5)  # warm up the renderer and torch
    rates = {key: [] for key in loops}
    for _ in range(rounds):
        for key, loop in loops.items():
            rates[key].append(loop.run(task, steps).summary())
    torch.set_num_threads(previous)
    return rates


def calls_per_second(call, repeats: int) -> float:
    """1 / the median wall time of `repeats` calls of `call()`, after one to warm up."""
    call()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        call()
        times.append(time.perf_counter() - start)
    return 1.0 / float(np.median(times))


def tabletop_rates(steps: int, repeats: int) -> dict[str, list[float]]:
    """Environment steps (50 ms of simulated time each) per wall second on Lift-R, each
    configuration measured `repeats` times, interleaved (these machines drift by ±30%)."""
    from diagrams.tabletop.env import TabletopEnv
    from diagrams.tabletop.gym import make_vector_env
    from diagrams.tabletop.policies import RandomPolicy, ScriptedPolicy

    def single(env, policy) -> float:
        env.reset(seed=0)
        policy.reset()
        start = time.perf_counter()
        for _ in range(steps):
            if env.step(policy(env)).truncated:
                env.reset(seed=1)
        return steps / (time.perf_counter() - start)

    def vector(envs, num_envs: int) -> float:
        envs.reset(seed=0)
        actions = np.random.default_rng(0).uniform(-1, 1, (steps // num_envs, num_envs, 5))
        start = time.perf_counter()
        for action in actions.astype(np.float32):
            envs.step(action)
        return len(actions) * num_envs / (time.perf_counter() - start)

    runs = {}
    for cameras in (False, True):
        env = TabletopEnv("Lift-R", cameras=cameras)
        label = "two 64x64 cameras" if cameras else "no cameras"
        runs[f"random actions, {label}"] = lambda env=env: single(env, RandomPolicy(0))
        runs[f"scripted pick-and-lift, {label}"] = lambda env=env: single(
            env, ScriptedPolicy(env.task)
        )
    envs = make_vector_env("Lift-R", 2)
    envs.reset(seed=0)
    runs["random actions, two cameras, 2 processes"] = lambda: vector(envs, 2)
    rates = {label: [] for label in runs}
    try:
        for _ in range(repeats):
            for label, run in runs.items():
                rates[label].append(run())
    finally:
        envs.close()
    return rates


def mppi_rates(repeats: int) -> dict[str, float]:
    """MPPI commands per second on the cart-pole: the simulator as the model at the
    thesis's 50 x 20 rollouts (and our 50 x 30), its exact step batched in torch
    (`ExactCartPole`, preset "exact": its temperature by effective sample size) at 20000 x 8
    and x 30, and Dynamics-Nets' transitions at
    20000 x 8 (the shipped Linear and Recurrent ones, and a Linear one with the 32-wide
    h_lin of an earlier shipped model, untrained: the time does not depend on the weights),
    the shipped Linear one also through its `forward` instead of
    `rollout_step`, and the Linear and Recurrent ones at the learned models' default
    20000 x 30 (preset "learned"). The settings take turns, one command each per round
    (this machine's speed drifts), and each rate is 1 / the median of `repeats` rounds
    after one to warm up."""
    import dataclasses as dc

    import torch

    from learned_systems.common.checkpoints import load_dynamics_net
    from learned_systems.dynamics.cartpole_control import (
        MPPI_PRESETS,
        CartPoleCost,
        ExactCartPole,
        SimulatorRollouts,
    )
    from learned_systems.dynamics.mppi import MPPI, batched_rollout
    from learned_systems.dynamics.networks import (
        SHIPPED_DYNAMICS_NET,
        SHIPPED_RECURRENT_DYNAMICS_NET,
        make_transition,
        pose_space_rollout,
    )

    commands = {}
    simulator = SimulatorRollouts(CartPoleCost())
    for horizon in (20, 30):
        config = preset(MPPI_PRESETS, "ground_truth", horizon=horizon)
        commands[f"simulator, 50 x {horizon}"] = (MPPI(simulator, 1, config), torch.zeros(4))
    exact = batched_rollout(ExactCartPole(), CartPoleCost())
    for horizon in (8, 30):
        config = preset(MPPI_PRESETS, "exact", horizon=horizon)
        label = f"exact model, {config.samples} x {horizon}"
        commands[label] = (MPPI(exact, 1, config), torch.zeros(4))
    shipped = load_dynamics_net(SHIPPED_DYNAMICS_NET).transition
    config = shipped.config
    pose_dim = config.pose_dim
    mppi_config = preset(MPPI_PRESETS, "ground_truth", samples=20000, horizon=8)
    transitions = {
        "linear transition": shipped,
        "linear, 32 wide": make_transition("linear", dc.replace(config, hidden=32)),
        "recurrent transition": load_dynamics_net(SHIPPED_RECURRENT_DYNAMICS_NET).transition,
    }
    for label, transition in transitions.items():
        state = torch.zeros(transition.state_dim)
        cost = pose_space_rollout(transition, torch.zeros(pose_dim))
        commands[f"{label}, 20000 x 8"] = (MPPI(cost, 1, mppi_config), state)
        if transition is shipped:  # the same rollouts through forward (rollout_step's baseline)
            forward = batched_rollout(transition, lambda s, u: (s[:, :pose_dim] ** 2).sum(-1))
            commands["linear, forward, 20000 x 8"] = (MPPI(forward, 1, mppi_config), state)
    default = dc.replace(
        mppi_config,
        samples=MPPI_PRESETS["learned"].samples,
        horizon=MPPI_PRESETS["learned"].horizon,
    )
    counts = f"{default.samples} x {default.horizon}"
    for label in ("linear transition", "recurrent transition"):
        transition = transitions[label]
        cost = pose_space_rollout(transition, torch.zeros(pose_dim))
        state = torch.zeros(transition.state_dim)
        commands[f"{label}, {counts}"] = (MPPI(cost, 1, default), state)
    times = {label: [] for label in commands}
    for round_ in range(repeats + 1):
        for label, (mppi, state) in commands.items():
            start = time.perf_counter()
            mppi.command(state)
            if round_:
                times[label].append(time.perf_counter() - start)
    return {label: 1.0 / float(np.median(t)) for label, t in times.items()}


def ivg_rates(repeats: int, steps: int) -> tuple[dict[str, float], dict[str, float]]:
    """IVG learner updates per second (H = 3, N = 5, random batches: the time does not
    depend on the data) for the paper and cpu configurations and the steps between them,
    and actor environment steps per second (policy + environment) against the
    environment alone with random actions."""
    from learned_systems.ivg.model import PRESETS, random_batch
    from learned_systems.ivg.training import Acting, Learner, make_env

    variants = {
        "paper (64x64, widths 32-64, B 32, 6 frames decoded)": preset(PRESETS, "paper"),
        "paper, 2 frames decoded": preset(PRESETS, "paper", decoded_frames=2),
        "paper, 32x32 images": preset(PRESETS, "paper", image_size=32),
        "paper, cpu widths": preset(
            PRESETS, "cpu", image_size=64, decoded_frames=None, batch_size=32
        ),
        "cpu (32x32, cpu widths, B 16, 2 frames)": preset(PRESETS, "cpu"),
        "cpu, state features (no images)": preset(PRESETS, "cpu", pixels=False),
    }
    updates = {}
    for label, config in variants.items():
        learner = Learner(config)
        batch = random_batch(config, batch=config.batch_size)
        updates[label] = calls_per_second(lambda agent=learner, b=batch: agent.update(b), repeats)
    actors = {}
    for label, config in (
        ("state agent (cpu), no cameras", preset(PRESETS, "cpu", pixels=False)),
        ("pixel agent (cpu), two 32x32 cameras", preset(PRESETS, "cpu")),
    ):
        env = make_env("Lift-R", config)
        acting = Acting(Learner(config).model)
        rng = np.random.default_rng(0)
        for name, act in (
            ("environment alone", lambda o, rng=rng: rng.uniform(-1, 1, 5)),
            ("with the policy", lambda o, acting=acting: acting(o)[0]),
        ):
            observation = env.reset(seed=0)
            start = time.perf_counter()
            for _ in range(steps):
                result = env.step(act(observation))
                observation = result.observation
                if result.truncated:
                    observation = env.reset(seed=1)
            actors[f"{label}: {name}"] = steps / (time.perf_counter() - start)
    return updates, actors


SECTIONS = ("inference", "servo", "render", "rtf", "generation", "tabletop", "mppi", "ivg")


def main(argv=None) -> None:
    parser = script_parser(__doc__)
    parser.add_argument("--frames", type=positive_int, default=30, help="renders per variant")
    parser.add_argument(
        "--duration", type=positive_float, default=5.0, help="simulated seconds for RTF"
    )
    parser.add_argument(
        "--gen-frames", type=positive_int, default=600, help="frames per generation run"
    )
    parser.add_argument(
        "--servo-steps", type=positive_int, default=90, help="control steps per servo run"
    )
    parser.add_argument(
        "--servo-rounds", type=positive_int, default=3, help="interleaved servo rounds"
    )
    parser.add_argument(
        "--servo-resolutions",
        type=_resolution,
        nargs="*",
        default=[(60, 80), (240, 320)],
        metavar="HxW",
        help="network input sizes timed with untrained networks, after the shipped model's own",
    )
    parser.add_argument(
        "--servo-input-fold",
        type=positive_int,
        default=1,
        metavar="F",
        help="the untrained networks' input fold at --servo-resolutions (ModelConfig.input_fold; "
        "default 1: the thesis's networks, their first conv at the input size)",
    )
    parser.add_argument(
        "--servo-mask-stride",
        type=_mask_stride,
        default=None,
        metavar="S",
        help="the untrained SE3-Pose-Nets' mask stride at --servo-resolutions (a power of 2; "
        "default: the shipped model's)",
    )
    parser.add_argument(
        "--inference-calls", type=positive_int, default=50, help="network calls per inference round"
    )
    parser.add_argument(
        "--tabletop-steps", type=positive_int, default=300, help="env steps per run"
    )
    parser.add_argument("--repeats", type=positive_int, default=3, help="tabletop runs per setting")
    parser.add_argument(
        "--mppi-repeats", type=positive_int, default=9, help="MPPI rounds per setting"
    )
    parser.add_argument("--sections", nargs="+", choices=SECTIONS, default=SECTIONS)
    args = parser.parse_args(argv)
    if "tabletop" in args.sections:
        print(
            f"Sawyer tabletop (Lift-R), {args.tabletop_steps} environment steps of 50 ms, "
            f"median (min-max) of {args.repeats} interleaved runs"
        )
        print(f"{'':<46}{'steps/s':>22}{'x real time':>13}")
        for label, rates in tabletop_rates(args.tabletop_steps, args.repeats).items():
            print(f"{label:<46}{_spread(rates):>22}{float(np.median(rates)) * 0.05:>13.2f}")
        print()
    if "mppi" in args.sections:
        import torch

        print(
            f"cart-pole MPPI, commands per second ({torch.get_num_threads()} torch threads, "
            f"median of {args.mppi_repeats} interleaved rounds)"
        )
        rates = mppi_rates(args.mppi_repeats)
        base = rates["simulator, 50 x 20"]
        print(f"{'model, rollouts x length':<40}{'Hz':>8}{'x simulator 50 x 20':>22}")
        for label, hz in rates.items():
            print(f"{label:<40}{hz:>8.1f}{hz / base:>22.2f}")
        print("(targets for the shipped Linear one: >= 36 Hz and >= 3x the simulator 50 x 20)")
        print()
    if "ivg" in args.sections:
        ivg_section(args)
    if "inference" in args.sections:
        inference_section(args)
    if "servo" in args.sections:
        servo_section(args)
    if "render" in args.sections:
        render_section(args)
    if "rtf" in args.sections:
        rtf_section(args)
    if "generation" in args.sections:
        generation_section(args)


def ivg_section(args) -> None:
    import torch

    updates, actors = ivg_rates(args.repeats, args.tabletop_steps)
    print(f"IVG learner, updates per second ({torch.get_num_threads()} torch threads)")
    base = next(iter(updates.values()))
    print(f"{'configuration':<56}{'updates/s':>10}{'x paper':>9}")
    for label, rate in updates.items():
        print(f"{label:<56}{rate:>10.2f}{rate / base:>9.1f}")
    print("IVG actor, environment steps per second (Lift-R)")
    for label, rate in actors.items():
        print(f"{label:<56}{rate:>10.1f}")
    print()


def inference_section(args) -> None:
    rounds = args.servo_rounds
    times = inference_times(rounds, args.inference_calls)
    print(
        f"visuomotor networks at the shipped model's input, 1 torch thread, ms per call, "
        f"median (min-max) of {rounds} interleaved rounds of {args.inference_calls} calls"
    )
    print(f"{'network step':<52}{'ms':>22}{'x faster':>20}")
    keys = list(times)
    for eager, fast in (keys[0:2], keys[2:4]):
        speedup = _spread([a / b for a, b in zip(times[eager], times[fast], strict=True)], 2)
        print(f"{eager:<52}{_spread(times[eager]):>22}")
        print(f"{fast:<52}{_spread(times[fast]):>22}{speedup:>20}")
    print()


def servo_section(args) -> None:
    rounds = args.servo_rounds
    print(
        f"visuomotor loop, Baxter, the 320x240 camera rendered at the networks' input size, "
        f"{args.servo_steps} control steps of 1/30 s, "
        f"median (min-max) of {rounds} interleaved rounds"
    )
    from learned_systems.common.checkpoints import load_flow_model
    from learned_systems.visuomotor.loop import SHIPPED_CHECKPOINT

    shipped = load_flow_model(SHIPPED_CHECKPOINT)[1]
    h, w = shipped["train_config"]["resolution"]
    fold = shipped["model_config"].get("input_fold", 1)
    size = f"{h}x{w}" + (f", folded by {fold}" if fold > 1 else "")
    with tempfile.TemporaryDirectory() as work:
        for threads in (1, 2):
            default = " (scripts/servo.py's default)" if threads == 1 else ""
            print(f"with {threads} torch thread(s){default}, the shipped model's input ({size}):")
            servo_table(servo_rates(args.servo_steps, Path(work), threads, rounds))
        for resolution in args.servo_resolutions:
            h, w = resolution
            stride = (
                ""
                if args.servo_mask_stride is None
                else f", the SE3-Pose-Net's masks at 1/{args.servo_mask_stride} of it"
            )
            if args.servo_input_fold > 1:
                stride += f", folded by {args.servo_input_fold}"
            print(
                f"with 1 torch thread, untrained networks of the shipped sizes seeing the "
                f"cloud at {h}x{w}{stride}:"
            )
            servo_table(
                servo_rates(
                    args.servo_steps,
                    Path(work),
                    1,
                    rounds,
                    (h, w),
                    args.servo_mask_stride,
                    args.servo_input_fold,
                )
            )
    print(
        "(targets: >= 30 Hz closed loop, >= 3x Algorithm 1's closed loop; the thesis's ~10 Hz "
        "for Algorithm 1 excludes the data association; its networks saw 240x320)"
    )
    print()


def servo_table(rates: dict[str, list[dict]]) -> None:
    """Prints `servo_rates`' loops (Hz and perception + control ms, `_spread`s) and the
    pose-space controllers' speed-ups over Algorithm 1 with and without its association."""
    labels = {
        "oracle": "oracle (true poses, no rendering)",
        "gn": "SE3-Pose-Nets, Gauss-Newton (Algorithm 2)",
        "gn_centroids": "SE3-Pose-Nets, Gauss-Newton, centroids",
        "bp": "SE3-Pose-Nets, backprop (Algorithm 2)",
        "obs": "SE3-Nets, Gauss-Newton (Algorithm 1)",
        "obs_alone": "  the same, less the simulator's data association",
        "gn_centroids_pipelined": "SE3-Pose-Nets, Gauss-Newton, centroids, pipelined",
        "obs_pipelined": "SE3-Nets, Gauss-Newton (Algorithm 1), pipelined",
    }
    print(f"{'controller':<58}{'loop Hz':>22}{'perception+control ms':>24}")
    rates["obs_alone"] = [_without_association(r) for r in rates["obs"]]
    for key in labels:
        hz = _spread([r["loop_hz"] for r in rates[key]])
        ms = _spread([r["controller_ms"] for r in rates[key]])
        print(f"{labels[key]:<58}{hz:>22}{ms:>24}")
    for key, name, baseline, what in [
        ("gn", "Algorithm 2 (GN)", "obs_alone", "without its association"),
        ("gn", "Algorithm 2 (GN)", "obs", "with its association"),
        ("gn_centroids", "centroids (GN)", "obs_alone", "without its association"),
        ("gn_centroids", "centroids (GN)", "obs", "with its association"),
        (
            "gn_centroids_pipelined",
            "centroids (GN), pipelined,",
            "obs_pipelined",
            "pipelined, with its association (which overlaps its networks: not subtracted)",
        ),
    ]:
        compute, loop = _speedups(rates[key], rates[baseline])
        print(
            f"  {name} vs Algorithm 1 {what}, per round: "
            f"perception + control {compute}x faster, closed loop {loop}x faster"
        )


def _speedups(runs: list[dict], baseline: list[dict]) -> tuple[str, str]:
    """How many times faster `runs` are than `baseline`'s, round by round, as `_spread`s:
    (perception + control, closed loop)."""
    pairs = list(zip(runs, baseline, strict=True))
    return (
        _spread([b["controller_ms"] / a["controller_ms"] for a, b in pairs], 2),
        _spread([a["loop_hz"] / b["loop_hz"] for a, b in pairs], 2),
    )


def _without_association(summary: dict) -> dict:
    """A servo run's rates less its data association's time (Algorithm 1's target points:
    the simulator's label render and rigid flow, which a real robot would replace by a
    tracker)."""
    return {
        "loop_hz": summary["loop_hz_without_association"],
        "controller_ms": summary["controller_ms"] - summary["association_ms"],
    }


def _mask_stride(text: str) -> int:
    """'S' -> S: a mask stride, a power of 2 (`ModelConfig.mask_stride`)."""
    try:
        stride = int(text)
    except ValueError:
        stride = 0
    if stride < 1 or stride & (stride - 1):
        raise argparse.ArgumentTypeError(f"a mask stride is a power of 2, not {text!r}")
    return stride


def _resolution(text: str) -> tuple[int, int]:
    """'HxW' -> (H, W): a network input size that divides the 240x320 camera image."""
    try:
        h, w = (int(n) for n in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected HxW such as 120x160, not {text!r}") from None
    if h <= 0 or w <= 0 or 240 % h or 320 % w or 240 // h != 320 // w:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not the 240x320 image subsampled by one integer stride"
        )
    return h, w


def _spread(values: list[float], digits: int = 1) -> str:
    """'median (min-max)' of values."""
    return f"{np.median(values):.{digits}f} ({min(values):.{digits}f}-{max(values):.{digits}f})"


def render_section(args) -> None:
    print(f"Baxter camera0, 320x240 depth+label, median of {args.frames} poses")
    results = {key: render_times(*key, args.frames) for key in VARIANTS}
    base = results[("primitive", 0.9)][0]
    full_mask = results[("realistic", 0.0)][1]
    print(f"{'variant':<28}{'ms/frame':>10}{'x primitive':>13}{'IoU vs full meshes':>20}")
    for (variant, decimation), (seconds, mask) in results.items():
        name = variant if variant == "primitive" else f"realistic, {decimation:.0%} removed"
        iou = (mask & full_mask).sum() / (mask | full_mask).sum()
        print(f"{name:<28}{1000 * seconds:>10.1f}{seconds / base:>13.2f}{iou:>20.3f}")


def rtf_section(args) -> None:
    print(f"\nBaxter station, primitive visuals, {args.duration:.0f} s of sinusoidal motion")
    with tempfile.TemporaryDirectory() as log_dir:
        rates = {m: real_time_factor(m, args.duration, Path(log_dir)) for m in MODES}
    plain, camera = rates["plain"][0], rates["camera"][0]
    print(f"{'':<44}{'real-time factor':>17}{'x slower':>10}{'x camera alone':>16}")
    for mode, label in MODES.items():
        rate, megabytes = rates[mode]
        extra = f"   {megabytes:.1f} MB per simulated second" if mode.startswith("log") else ""
        print(f"{label:<44}{rate:>17.2f}{plain / rate:>10.2f}{camera / rate:>16.2f}{extra}")


def generation_section(args) -> None:
    print("\ndata generation, 320x240 depth + labels + poses, frames/s (x real time at 30 fps)")
    print(f"{'scenario':<20}{'1 worker':>18}{'2 workers':>18}{'ratio':>8}")
    for scenario in ("baxter", "boxes_single"):
        one = generation_rate(scenario, args.gen_frames, 1)
        two = generation_rate(scenario, args.gen_frames, 2)
        cells = f"{one:>9.1f} ({one / 30:4.1f}x){two:>10.1f} ({two / 30:4.1f}x)"
        print(f"{scenario:<20}{cells}{two / one:>8.2f}")


if __name__ == "__main__":
    main()
