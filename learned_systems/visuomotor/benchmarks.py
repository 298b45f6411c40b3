"""Timings of the visuomotor networks and control loops (`scripts/bench.py`'s inference
and servo sections)."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

from learned_systems.common.presets import preset
from learned_systems.common.timing import calls_per_second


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
