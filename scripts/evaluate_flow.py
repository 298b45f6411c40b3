#!/usr/bin/env python3
"""Evaluate trained flow models side by side on a data set's test split: the flow table
(per-point MSE in cm² and RMSE in cm over points moving > 1 mm, as thesis Tables 2.1 and
3.1), multi-step rollouts (error vs horizon; SE3-Pose-Nets also in pose space, Fig. 3.6),
pose consistency (pose error vs joint error, Fig. 3.7) and the learned masks.

Example:
  python scripts/evaluate_flow.py --checkpoint runs/se3posenet/checkpoints/last.pt \\
      runs/se3net/checkpoints/last.pt --data data/baxter --out runs/eval --json runs/eval/flow.json
"""

from __future__ import annotations

import csv
import sys
from collections import Counter
from pathlib import Path

import numpy as np

from diagrams.cli import (
    existing_file,
    nonnegative_int,
    output_folder,
    positive_int,
    script_parser,
    writable_file,
)
from diagrams.data.format import read_meta
from diagrams.sim.sensors import DEPTH_NOISE
from learned_systems.common.checkpoints import CheckpointError, load_flow_model
from learned_systems.common.devices import add_device_argument, resolve_device
from learned_systems.common.run_folder import finish_run, read_results
from learned_systems.flow.datasets import ASSOCIATION_NOISE, FlowPairs
from learned_systems.flow.evaluation import (
    flow_table,
    link_flow_ratios,
    markdown_table,
    mask_grid,
    mask_link_shares,
    model_label,
    model_name,
    moving_parts,
    pose_consistency,
    pose_geometry,
    predict,
    rollout_errors,
)


def main(argv=None) -> int:
    parser = script_parser(__doc__)
    parser.add_argument("--checkpoint", type=existing_file, nargs="+", required=True)
    parser.add_argument("--data", type=Path, required=True)
    parser.add_argument("--split", default="test", choices=["train", "val", "test"])
    parser.add_argument(
        "--depth-noise",
        choices=sorted(DEPTH_NOISE),
        help="the flow table on clouds with this depth noise, against the true flow (thesis "
        "Table 2.2: scaled, SD 0.75 cm growing with depth; unscaled, SD 1.5 cm)",
    )
    parser.add_argument(
        "--association-noise",
        choices=sorted(ASSOCIATION_NOISE),
        help="also score the flow targets this association noise makes of the split against "
        "the true flow, as a model (targets_NOISE: what fitting those targets exactly scores; "
        "thesis Table 2.3)",
    )
    parser.add_argument(
        "--pairs", type=nonnegative_int, default=0, help="evaluate the first N pairs (0 = all)"
    )
    parser.add_argument("--horizon", type=positive_int, default=8, help="rollout steps")
    parser.add_argument(
        "--out", type=output_folder, help="folder for table.md, results.json and the figures"
    )
    parser.add_argument("--json", type=writable_file, help="write every number here")
    parser.add_argument(
        "--only-joints",
        nargs="+",
        metavar="NAME",
        help="also split each model's flow error by link over the pairs in which only these "
        "joints move (names as in the data set, e.g. right_w0 right_w1)",
    )
    parser.add_argument(
        "--pose-geometry",
        action="store_true",
        help="SE3-Pose-Nets: also measure how far each link's pose sits from its points and "
        "how much of each single joint's turn the transition's deltas hold "
        "(evaluation.pose_geometry)",
    )
    add_device_argument(parser)
    args = parser.parse_args(argv)
    device = resolve_device(args.device)
    loaded = []
    try:
        for path in args.checkpoint:
            loaded.append((path, *load_flow_model(path, device=device)))
    except CheckpointError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    # A model's key is its name, or, when several checkpoints hold that model, name@RUN
    # for a run's last.pt, name@RUN-best for its best.pt, name@FILE for any other file.
    count = Counter(checkpoint["model_name"] for _, _, checkpoint in loaded)
    models, runs, paths = {}, {}, {}
    for path, model, checkpoint in loaded:
        key = checkpoint["model_name"]
        if count[key] > 1 and path.parent.name != "checkpoints":
            key += f"@{path.stem}"
        elif count[key] > 1:
            run = path.parent.parent.name
            key += f"@{run}" if path.stem == "last" else f"@{run}-{path.stem}"
        if key in models:
            print(f"error: two checkpoints are both {key}", file=sys.stderr)
            return 2
        models[key], runs[key], paths[key] = model, checkpoint, path
    resolutions = {tuple(c["train_config"]["resolution"]) for c in runs.values()}
    if len(resolutions) != 1:
        print(
            f"error: the checkpoints were trained at different resolutions {resolutions}",
            file=sys.stderr,
        )
        return 2
    (resolution,) = resolutions
    meta = read_meta(args.data)
    unknown = sorted(set(args.only_joints or []) - set(meta.joint_names))
    if unknown:
        print(f"error: the data set has no joints {unknown}: {meta.joint_names}", file=sys.stderr)
        return 2
    results = flow_table(
        models,
        args.data,
        resolution,
        args.split,
        args.pairs,
        depth_noise=args.depth_noise,
        association_noise=args.association_noise,
    )
    timing = {}
    for name, path in paths.items():
        trained = read_results(path.parent.parent)
        metrics = path.parent.parent / "metrics.csv"
        if trained is not None and "train_seconds" in trained and metrics.exists():
            with open(metrics) as rows:
                rates = [float(row["samples_per_s"]) for row in csv.DictReader(rows)]
            timing[name] = {
                "train_seconds": trained["train_seconds"],
                "samples_per_s": float(np.median(rates)) if rates else 0.0,
            }
    table = markdown_table(results, timing, meta.kind)
    print(table)
    report = {"split": args.split, "resolution": resolution, "flow": results, "timing": timing}
    report["depth_noise"] = args.depth_noise
    report["association_noise"] = args.association_noise
    if args.pose_geometry:
        report["pose_geometry"] = geometry_report(models, args.data, args.split, resolution, meta)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "table.md").write_text(table + "\n")
        data = FlowPairs(args.data, args.split, resolution=resolution)
        longest = (max(q.frames for q in data.sequences) - 1) // data.k
        horizon = min(args.horizon, longest)
        if horizon < args.horizon:
            print(f"rollouts over {horizon} steps, the most the data's sequences hold")
        report["rollouts"] = {}
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(5, 3.5))
        steps = np.arange(1, horizon + 1)
        for name, model in models.items():
            if model_name(name) == "nomotion":
                continue
            errors = rollout_errors(model, data, horizon)
            report["rollouts"][name] = {mode: e.tolist() for mode, e in errors.items()}
            ax.plot(steps, errors["cloud"], "o-", label=f"{model_label(name)} (point cloud)")
            if "pose" in errors:
                ax.plot(steps, errors["pose"], "s--", label=f"{model_label(name)} (pose space)")
        ax.set(
            xlabel=f"steps of {data.k} frames",
            ylabel="flow RMSE (cm)",
            title="multi-step prediction",
        )
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(args.out / "rollout.png", dpi=90)
        plt.close(fig)
        for name, model in models.items():
            if model_name(name) == "nomotion":
                continue
            if hasattr(model, "transition"):
                joints, poses = pose_consistency(model, data)
                order = np.argsort(joints)
                bins = np.array_split(order, 8)
                report.setdefault("pose_consistency", {})[name] = {
                    "joint_error_rad": [float(joints[b].mean()) for b in bins],
                    "pose_error": [float(poses[b].mean()) for b in bins],
                    "spearman": float(_spearman(joints, poses)),
                }
                fig, ax = plt.subplots(figsize=(4.5, 3.5))
                ax.scatter(joints, poses, s=4, alpha=0.4)
                ax.plot(
                    report["pose_consistency"][name]["joint_error_rad"],
                    report["pose_consistency"][name]["pose_error"],
                    "r-o",
                )
                ax.set(xlabel="joint error (rad)", ylabel="pose error", title=model_label(name))
                fig.tight_layout()
                fig.savefig(args.out / f"pose_consistency_{name}.png", dpi=90)
                plt.close(fig)
            links = link_flow_report(model, data, meta, args.only_joints)
            report.setdefault("link_flow", {})[name] = links
            for group, found in list(links.items())[1:]:
                ratios = ", ".join(
                    f"{link} {r:.2f}"
                    for link, r in found["error_over_no_motion"].items()
                    if r is not None
                )
                print(
                    f"{model_label(name)}, {found['pairs']} pairs with {group} moving: "
                    f"flow error / no motion per link: {ratios}"
                )
            if "masks" in predict(model, _one(data)):
                mask_grid(model, data, args.out / f"masks_{name}.png")
                shares = mask_link_shares(model, data)
                parts = moving_parts(shares)
                report.setdefault("masks", {})[name] = {
                    "link_shares": shares.round(4).tolist(),
                    "moving_parts": parts,
                }
                print(
                    f"{model_label(name)}: the moving links fall into "
                    f"{parts} of {shares.shape[1]} masks"
                )
    finish_run(args.out, report, json_path=args.json)
    return 0


def geometry_report(models: dict, directory, split: str, resolution, meta) -> dict:
    """`pose_geometry` of each SE3-Pose-Net, printed and keyed by link and joint names
    (NaN as None)."""
    data = FlowPairs(directory, split, resolution=resolution)
    links = link_names(meta)
    report = {}
    for name, model in models.items():
        if not hasattr(model, "transition"):
            continue
        found = pose_geometry(model, data)
        offsets = found["center_offset_m"]
        print(f"{model_label(name)}: pose centre to its link's points (m): ")
        print("  " + ", ".join(f"{links[i]} {offsets[i]:.3f}" for i in range(1, len(links))))
        for j, joint in enumerate(meta.joint_names):
            held = found["rotation_recovered"][j, j + 1 :]
            print(
                f"  only {joint} turning ({found['pairs'][j]} pairs, the camera sees "
                f"{found['visible_motion'][j]:.1f} m of flow per rad): share of the turn in "
                "the deltas of the links it turns: " + " ".join(f"{v:.2f}" for v in held)
            )
        report[name] = {
            "center_offset_m": dict(zip(links[1:], _nulls(offsets[1:]), strict=True)),
            "rotation_recovered": {
                joint: _nulls(found["rotation_recovered"][j])
                for j, joint in enumerate(meta.joint_names)
            },
            "pairs": dict(zip(meta.joint_names, found["pairs"].tolist(), strict=True)),
            "visible_motion_m_per_rad": dict(
                zip(meta.joint_names, _nulls(found["visible_motion"]), strict=True)
            ),
        }
    return report


def link_names(meta) -> list[str]:
    """Each label's name: "background", then its bodies' names joined by " + "."""
    return ["background"] + [
        " + ".join(body.split("::")[-1] for body in meta.label_names[str(k)])
        for k in range(1, len(meta.label_names))
    ]


def _nulls(values) -> list:
    return [None if not np.isfinite(v) else round(float(v), 4) for v in values]


def link_flow_report(model, data, meta, only_joints) -> dict:
    """`link_flow_ratios` over all pairs and, if asked, over those in which only
    `only_joints` move, keyed by the links' label names (NaN as None)."""
    names = link_names(meta)
    groups = {"all pairs": None}
    if only_joints:
        groups["only " + " ".join(only_joints)] = [meta.joint_names.index(j) for j in only_joints]
    report = {}
    for group, joints in groups.items():
        ratios, used = link_flow_ratios(model, data, only_joints=joints)
        pairs = zip(names, ratios, strict=True)
        report[group] = {
            "pairs": used,
            "error_over_no_motion": {n: None if np.isnan(r) else float(r) for n, r in pairs},
        }
    return report


def _one(data):
    return {k: v[None] for k, v in data[0].items()}


def _spearman(a, b) -> float:
    ra, rb = np.argsort(np.argsort(a)), np.argsort(np.argsort(b))
    return float(np.corrcoef(ra, rb)[0, 1])


if __name__ == "__main__":
    sys.exit(main())
