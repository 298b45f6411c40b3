#!/usr/bin/env python3
"""Benchmarks, measured side by side in one run (`make bench`).

Prints: the visuomotor networks' time per call in eval mode and as the systems run them
(`networks.for_inference`), depth+label render time per 320x240 frame for each visual
variant (and the ratio to the primitive one), the realistic meshes' silhouette agreement
with the undecimated meshes, and the Baxter station's real-time factor plain, with the
30 Hz camera, and with MCAP logging (and the log's MB per simulated second),
data-generation throughput in one process and with two Ray workers, the visuomotor control
loop's rate for pose-space control (SE3-Pose-Nets, Algorithm 2) against
observation-space control (SE3-Nets, Algorithm 1), the Sawyer tabletop's environment
steps per second (and x real time) without cameras, with both 64x64 cameras, and with
two environment processes, the cart-pole MPPI's command rate with the simulator and its
exact batched step against Dynamics-Nets' transitions, and the IVG learner's updates per
second (paper and cpu configurations, and what each reduction buys), its actors'
environment steps per second, and the steps per second its training loop collects with
no actor, one and two Ray actors.
`--sections` picks some of them.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from diagrams.cli import positive_float, positive_int, script_parser
from diagrams.data.benchmarks import generation_rate
from diagrams.sim.benchmarks import MODES, VARIANTS, real_time_factor, render_times
from diagrams.tabletop.benchmarks import tabletop_rates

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
    parser.add_argument(
        "--collection-steps",
        type=positive_int,
        default=4000,
        help="environment steps per IVG training-loop run (actors 0, 1, 2)",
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

        from learned_systems.dynamics.benchmarks import mppi_rates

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

    from learned_systems.ivg.benchmarks import collection_rates, ivg_rates

    updates, actors = ivg_rates(args.repeats, args.tabletop_steps)
    print(f"IVG learner, updates per second ({torch.get_num_threads()} torch threads)")
    base = next(iter(updates.values()))
    print(f"{'configuration':<56}{'updates/s':>10}{'x paper':>9}")
    for label, rate in updates.items():
        print(f"{label:<56}{rate:>10.2f}{rate / base:>9.1f}")
    print("IVG actor, environment steps per second (Lift-R)")
    for label, rate in actors.items():
        print(f"{label:<56}{rate:>10.1f}")
    rates = collection_rates(args.collection_steps)
    print(
        f"IVG training loop, environment steps per second collected ({args.collection_steps} "
        "steps, Lift-R, cpu state agent, no updates)"
    )
    print(f"{'actors':<56}{'steps/s':>10}{'x learner alone':>17}")
    for count, rate in rates.items():
        label = "0: the learner's own episodes" if count == 0 else f"{count} Ray actor(s)"
        print(f"{label:<56}{rate:>10.1f}{rate / rates[0]:>17.2f}")
    print()


def inference_section(args) -> None:
    from learned_systems.visuomotor.benchmarks import inference_times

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
    from learned_systems.visuomotor.benchmarks import servo_rates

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
    from diagrams.cluster import connect

    start = time.perf_counter()
    connect(None, 2)
    print(f"\nRay start-up (local, once per process): {time.perf_counter() - start:.1f} s")
    print("data generation, 320x240 depth + labels + poses, frames/s (x real time at 30 fps)")
    print(f"{'scenario':<20}{'1 process':>18}{'2 Ray workers':>18}{'ratio':>8}")
    for scenario in ("baxter", "boxes_single"):
        one = generation_rate(scenario, args.gen_frames, 1)
        two = generation_rate(scenario, args.gen_frames, 2)
        cells = f"{one:>9.1f} ({one / 30:4.1f}x){two:>10.1f} ({two / 30:4.1f}x)"
        print(f"{scenario:<20}{cells}{two / one:>8.2f}")


if __name__ == "__main__":
    main()
