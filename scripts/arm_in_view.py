#!/usr/bin/env python3
"""How often the Baxter's camera sees the right arm's lower forearm and hand whole.

Draws random right-arm configurations in the data generator's joint box and counts those
whose last two links touch no image border and whose hand covers at least
`MIN_HAND_FRACTION` of the image (`BaxterGenerator.arm_in_view`), splitting the failures
into "on the border" and "too small or hidden", with the hand's median pixel count. The
camera is the scenario's, or one placed at `--camera` looking at `--aim`. With `--tasks`
it also counts the servo benchmark's starts and goals in view.

Example:
  python scripts/arm_in_view.py --joint-range 0.8 --configurations 200 --tasks 11
  python scripts/arm_in_view.py --camera 1.75 0.96 1.57 --aim 0.45 -0.65 1.2
"""

from __future__ import annotations

import json
import sys

import numpy as np
from tqdm import tqdm

from diagrams.cli import finite_float, nonnegative_int, positive_float, positive_int, script_parser
from diagrams.data.baxter import MIN_HAND_FRACTION, BaxterGenerator
from diagrams.data.common import ArmMotionConfig, DatasetConfig
from diagrams.sim.station import camera_looking_at


def view_counts(generator: BaxterGenerator, configurations: np.ndarray) -> dict:
    """In view, on the border and too small (or hidden), as fractions, and the hand's
    median pixels, over `configurations` (N, 7) rad."""
    scene, last = generator.scene, generator._last_link
    border = small = 0  # counts (ints)
    hand = []
    for q in tqdm(configurations, desc="rendering", unit="configuration", leave=False):
        _, bodies, _ = scene.render(generator._full(q))
        links = generator._link_of_body[bodies]
        seen = [links == link for link in (last - 1, last)]
        touches = any(s[0].any() or s[-1].any() or s[:, 0].any() or s[:, -1].any() for s in seen)
        border += int(touches)
        small += int(not touches and seen[1].mean() < MIN_HAND_FRACTION)
        hand.append(int(seen[1].sum()))
    n = len(configurations)
    return {
        "configurations": n,
        "in_view": (n - border - small) / n,
        "on_border": border / n,
        "too_small_or_hidden": small / n,
        "hand_pixels_median": float(np.median(hand)),
    }


def main(argv=None) -> int:
    parser = script_parser(__doc__)
    parser.add_argument("--joint-range", type=positive_float, default=0.8, help="rad")
    parser.add_argument("--configurations", type=positive_int, default=200)
    parser.add_argument("--seed", type=nonnegative_int, default=0)
    parser.add_argument("--camera", type=finite_float, nargs=3, metavar=("X", "Y", "Z"))
    parser.add_argument("--aim", type=finite_float, nargs=3, metavar=("X", "Y", "Z"))
    parser.add_argument("--tasks", type=positive_int, help="also count N benchmark tasks")
    args = parser.parse_args(argv)
    if (args.camera is None) != (args.aim is None):
        parser.error("--camera and --aim go together")
    generator = BaxterGenerator(DatasetConfig(motion=ArmMotionConfig(joint_range=args.joint_range)))
    if args.camera is not None:
        try:
            generator.scene.place_camera(camera_looking_at(args.camera, args.aim))
        except ValueError as error:
            parser.error(f"--camera/--aim: {error}")
    rng = np.random.default_rng(args.seed)
    result = view_counts(
        generator, rng.uniform(generator.lower, generator.upper, (args.configurations, 7))
    )
    if args.tasks:
        from learned_systems.visuomotor.tasks import benchmark_tasks

        box = (generator.lower, generator.upper)
        tasks = benchmark_tasks(args.tasks, args.seed, box=box)
        starts = [bool(generator.arm_in_view(np.array(t.start))) for t in tasks]
        goals = [bool(generator.arm_in_view(np.array(t.goal))) for t in tasks]
        result["tasks"] = {
            "starts_in_view": sum(starts),
            "goals_in_view": sum(goals),
            "both_in_view": sum(a and b for a, b in zip(starts, goals, strict=True)),
            "of": args.tasks,
        }
    print(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
