#!/usr/bin/env python3
"""Write a results document from its manifest and the run folders the manifest names.

A manifest (`docs/results/NAME.yaml`) lists the rows of one experiment family: for each
row, what it changes, the commands that made it, and the run folders those commands
wrote. Its `table` names the kind of rows (`TABLES`): "pose_space" (the default: a servo
run per row, with its model's training run unless the row is the oracle's), "tabletop"
(an agent's training run per row, `scripts/train_ivg.py`, whose learning curves are also
drawn beside the document), "flow" (a model's flow error in an `evaluate_flow.py --json`
report per row), "cartpole" (a model's runs in a `cartpole_mppi.py` run folder) or
"servo" (one controller under one perturbation of a `servo.py` run folder per row). This
script reads each run folder's result files and writes the table beside the manifest
(`docs/results/NAME.md`), so that rerunning the commands and then this script
regenerates the document. A row whose run folders are missing keeps the cells it has in
the document being rewritten (run folders are not in the repository: a checkout that lacks
them rewrites the document without losing what was measured where they were); a row in
neither is listed as not run.

Example:
  python scripts/results.py docs/results/pose_space.yaml
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import yaml

from diagrams.cli import script_parser
from learned_systems.common.run_folder import read_csv, read_results

JOINTS = ["s0", "s1", "e0", "e1", "w0", "w1", "w2"]


class ManifestError(ValueError):
    """A manifest that is not a mapping with a title and a list of rows."""


def read_manifest(path: Path) -> dict:
    try:
        manifest = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as error:
        raise ManifestError(f"cannot read the manifest {path}: {error}") from error
    if not isinstance(manifest, dict) or not isinstance(manifest.get("rows"), list):
        raise ManifestError(f"{path}: a manifest is a mapping with 'title' and a list 'rows'")
    kind = manifest.setdefault("table", "pose_space")
    if kind not in TABLES:
        raise ManifestError(f"{path}: table must be one of {', '.join(TABLES)}, not {kind!r}")
    for i, row in enumerate(manifest["rows"]):
        missing = {"name", "change", "commands", *TABLES[kind][2]} - set(row)
        if missing:
            raise ManifestError(f"{path}: row {i} lacks {', '.join(sorted(missing))}")
    return manifest


def _json(path: Path) -> dict | None:
    return json.loads(path.read_text()) if path.is_file() else None


def servo_summary(runs: list[dict]) -> dict:
    """Successes, the mean and sd over tasks of each task's mean final joint error (deg),
    the mean |w0|, |w1| final errors (deg) and the diverged tasks of one controller's runs."""
    final = np.array([r["final_error_deg"] for r in runs])
    mean = final.mean(axis=1)
    wrist = np.abs(final[:, 4:6]).mean(axis=0)
    return {
        "successes": f"{sum(r['success'] for r in runs)}/{len(runs)}",
        "error": f"{mean.mean():.2f} ± {mean.std():.2f}",
        "wrist": (wrist[0], wrist[1]),
        "diverged": str(sum(r["diverged"] for r in runs)),
    }


def servo_cell(runs: list[dict] | None) -> str:
    """'successes/tasks, mean ± sd final error (deg), w0 w1 (deg)' of one controller."""
    if not runs:
        return "–"
    summary = servo_summary(runs)
    w0, w1 = summary["wrist"]
    return f"{summary['successes']}, {summary['error']} (w0 {w0:.1f}, w1 {w1:.1f})"


def servo_row(row: dict, root: Path) -> list[str] | None:
    """One controller (`controller`: "gn", "bp" or "obs") under one perturbation
    (`perturbation`, default "none") of a `servo.py` run folder (`servo_run`), or None
    when the run or that pair is missing."""
    servo = _json(root / row["servo_run"] / "results.json") or {}
    runs = servo.get(f"{row['controller']}/{row.get('perturbation', 'none')}")
    if not runs:
        return None
    summary = servo_summary(runs)
    rates = [r["loop_hz"] for r in runs]
    return [
        row["name"],
        row["change"],
        summary["successes"],
        summary["error"],
        "{:.1f} / {:.1f}".format(*summary["wrist"]),
        summary["diverged"],
        f"{np.median(rates):.1f} ({min(rates):.1f}-{max(rates):.1f})",
    ]


SERVO_HEADER = [
    "condition",
    "setting",
    "successes",
    "final joint error (deg, mean ± sd over tasks)",
    "w0 / w1 final error (deg)",
    "diverged",
    "loop Hz, median (range)",
]


def pose_space_row(row: dict, root: Path) -> list[str] | None:
    """One row of the pose-space ablation table, or None when its runs are missing; the
    servo cells are of the row's `perturbation` (default "none", `servo.py --perturbation`),
    backprop's from the row's `bp_run` when it has one (a servo run of its own)."""
    condition = row.get("perturbation", "none")
    train = read_results(root / row["train_run"]) if "train_run" in row else {}
    servo = _json(root / row["servo_run"] / "results.json")
    if train is None or servo is None:
        return None
    config = _json(root / row["servo_run"] / "config.json") or {}
    backprop = (_json(root / row["bp_run"] / "results.json") or {}) if "bp_run" in row else servo
    sensitivity = servo.get("sensitivity")
    if sensitivity:
        moved = sensitivity["encoded"]
        norms = " ".join(f"{v:.3f}" for v in moved[:6])
        ratios = f"{moved[4] / moved[0]:.2f} / {moved[5] / moved[0]:.2f}"
        cosines = f"{sensitivity['cosine'][4]:.2f} / {sensitivity['cosine'][5]:.2f}"
    else:
        norms = ratios = cosines = "–"
    bound = servo.get("encoder_bound")
    flow = train.get("best_flow_mse_cm2", train.get("final_flow_mse_cm2"))
    held, centres = geometry_cells(_json(root / row["geometry"]) if "geometry" in row else None)
    return [
        row["name"],
        row["change"],
        "–" if flow is None else f"{flow:.3f}",
        norms,
        ratios,
        cosines,
        held,
        centres,
        servo_cell(servo.get(f"gn/{condition}") or oracle_runs(servo, config, condition, "gn")),
        servo_cell(backprop.get(f"bp/{condition}") or oracle_runs(servo, config, condition, "bp")),
        "–"
        if not bound
        else f"{bound['successes']}/{bound['tasks']}, {bound['mean_final_error_deg']:.2f}",
    ]


def oracle_runs(servo: dict, config: dict, condition: str, method: str) -> list[dict] | None:
    """The oracle's runs of `condition` in a servo run's results when its config.json
    (`config`) ran the oracle by `method` ("gn" unless `oracle_method` says), else None."""
    if config.get("oracle_method", "gn") != method:
        return None
    return servo.get(f"oracle/{condition}")


def geometry_cells(evaluation: dict | None) -> tuple[str, str]:
    """The pose-geometry cells of an `evaluate_flow.py --pose-geometry --json` report:
    the median share of s0's, w0's and w1's turn that the deltas hold over the links each
    joint turns, and the distance of the last two links' poses from their points."""
    if not evaluation or not evaluation.get("pose_geometry"):
        return "–", "–"
    (found,) = evaluation["pose_geometry"].values()
    turns = found["rotation_recovered"]

    def held(joint: str) -> str:
        values = [v for v in turns[joint] if v is not None]
        return f"{np.median(values):.2f}" if values else "–"

    offsets = list(found["center_offset_m"].values())[-2:]
    return (
        " / ".join(held(j) for j in ("right_s0", "right_w0", "right_w1")),
        " / ".join("–" if v is None else f"{v:.2f}" for v in offsets),
    )


POSE_SPACE_HEADER = [
    "row",
    "change (one at a time, against the baseline)",
    "validation flow MSE (cm²)",
    "‖Δp‖ per 0.1 rad, s0 s1 e0 e1 w0 w1",
    "w0/s0, w1/s0",
    "cosine predicted vs encoded, w0 / w1",
    "share of a joint's turn in the deltas, s0 / w0 / w1",
    "pose centre to its link's points, lower forearm / hand (m)",
    "GN: successes, final error (deg)",
    "backprop: successes, final error (deg)",
    "encoder bound: successes, error (deg)",
]


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    """The table, without the columns that no row measured ("–" throughout)."""
    kept = [i for i in range(len(header)) if not rows or any(r[i] != "–" for r in rows)]
    header, rows = [header[i] for i in kept], [[r[i] for i in kept] for r in rows]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(cells) + " |" for cells in rows]
    return "\n".join(lines)


LIFTED_REWARD = 1.5
"""A Lift episode lifted the cube when its final LIFT reward exceeds this: reach (1) and
grasp (0.5) give 1.5 with the cube still on the table; more is height above 3 cm."""


def evaluation_cells(folder: Path) -> tuple[str, str]:
    """An `evaluate_policy.py` run folder's return (mean ± sd) and how many of its
    episodes lifted, or "–" twice when it is missing."""
    summary = read_results(folder)
    if summary is None:
        return "–", "–"
    final = [float(e["final_reward"]) for e in read_csv(folder / "eval.csv")]
    lifted = f"{sum(r > LIFTED_REWARD for r in final)}/{len(final)}"
    return f"{summary['mean']:.1f} ± {summary['std']:.1f}", lifted


def tabletop_row(row: dict, root: Path) -> list[str] | None:
    """One agent's run (`scripts/train_ivg.py`): its budget, training returns, greedy
    evaluation (eval/), the greedy evaluation of the policy its evaluations during
    training picked (eval_best/, `--eval-every`) and, where `evaluate_policy.py --sample`
    wrote eval_sampled/ in the run folder, the sampled policy's; None when the run is
    missing."""
    run = root / row["run"]
    episodes_file, config = run / "episodes.csv", _json(run / "config.json")
    if not episodes_file.is_file() or config is None:
        return None
    episodes = read_csv(episodes_file)
    metrics_file = run / "metrics.csv"
    updates = "–"
    if metrics_file.is_file():
        rows = read_csv(metrics_file)
        updates = f"{int(rows[-1]['updates']):,}" if rows else "0"
    returns = np.array([float(e["return"]) for e in episodes])
    last = episodes[-1] if episodes else {"env_steps": 0, "wall_time": 0}
    return [
        row["name"],
        row["change"],
        f"{int(last['env_steps']):,}",
        updates,
        f"{float(last['wall_time']) / 60:.0f}",
        f"{returns[-50:].mean():.1f}" if len(returns) else "–",
        *evaluation_cells(run / "eval"),
        *evaluation_cells(run / "eval_best"),
        *evaluation_cells(run / "eval_sampled"),
    ]


TABLETOP_HEADER = [
    "agent",
    "setting",
    "environment steps",
    "updates",
    "wall time (min)",
    "mean return, last 50 training episodes",
    "greedy return (mean ± sd)",
    "greedy episodes that lift",
    "best evaluated policy: greedy return",
    "best evaluated policy: episodes that lift",
    "sampled return (mean ± sd)",
    "sampled episodes that lift",
]


def flow_row(row: dict, root: Path) -> list[str] | None:
    """One model of an `evaluate_flow.py --json` report (its key `model`, "name" or
    "name@run"), beside the thesis's numbers for that model on the report's data set
    `kind` (default "baxter"), or None when the report or the model is missing."""
    from learned_systems.flow.evaluation import THESIS, model_name

    report = _json(root / row["report"])
    if report is None or row["model"] not in report.get("flow", {}):
        return None
    found, name = report["flow"][row["model"]], model_name(row["model"])
    thesis = dict(THESIS.get(row.get("kind", "baxter"), []))

    def cell(label_start: str) -> str:
        values = next((v for k, v in thesis.items() if k.startswith(label_start)), {})
        return str(values.get(name, "–"))

    timing = report.get("timing", {}).get(row["model"])
    return [
        row["name"],
        row["change"],
        f"{found['flow_mse_cm2']:.3f}",
        f"{found['flow_rmse_cm']:.3f}",
        cell("thesis Table 2.1"),
        cell("thesis Table 3.1"),
        "–" if timing is None else f"{timing['train_seconds'] / 60:.0f}",
    ]


FLOW_HEADER = [
    "model",
    "setting",
    "flow MSE (cm², ours)",
    "flow RMSE (cm, ours)",
    "thesis Table 2.1 MSE",
    "thesis Table 3.1 RMSE (simulated)",
    "training (min)",
]


def cartpole_row(row: dict, root: Path) -> list[str] | None:
    """One model's runs in a `scripts/cartpole_mppi.py` run folder (`run`, `model`):
    MPPI's rollouts, the mean cost on the true state, balanced runs and the control rate,
    beside thesis Table 3.3, or None when the run or the model is missing."""
    from learned_systems.dynamics.cartpole_control import THESIS_TABLE_3_3

    results = _json(root / row["run"] / "results.json")
    if results is None or row["model"] not in results:
        return None
    runs = results[row["model"]]
    costs = [r["average_cost"] for r in runs]
    samples, horizon = runs[0]["rollouts"]
    return [
        row["name"],
        row["change"],
        f"{samples} x {horizon}",
        f"{np.mean(costs):.2f} ± {np.std(costs):.2f}",
        f"{sum(r['balanced'] for r in runs)}/{len(runs)}",
        f"{np.median([r['control_hz'] for r in runs]):.1f}",
        THESIS_TABLE_3_3[row["model"]],
    ]


CARTPOLE_HEADER = [
    "model",
    "setting",
    "MPPI rollouts x length",
    "mean cost (true state)",
    "balanced",
    "control Hz",
    "thesis Table 3.3 (rollouts x length, loss, Hz)",
]


TABLES = {
    "pose_space": (pose_space_row, POSE_SPACE_HEADER, ("servo_run",)),
    "tabletop": (tabletop_row, TABLETOP_HEADER, ("run",)),
    "flow": (flow_row, FLOW_HEADER, ("report", "model")),
    "cartpole": (cartpole_row, CARTPOLE_HEADER, ("run", "model")),
    "servo": (servo_row, SERVO_HEADER, ("servo_run", "controller")),
}
"""Each table kind: (row function, header, the run keys a row must have)."""


def learning_curves(
    manifest: dict, root: Path, path: Path, kept: dict | None = None
) -> Path | None:
    """The measured rows' learning curves in one PNG (`plot_learning_curves`), each named
    by its row, or None. The figure already at `path` stays as it is when a row the
    earlier document tabulated (`kept`, its `documented_cells`) has no run folder here:
    it drew that row's curve."""
    kept = kept or {}
    present = [(root / row["run"] / "episodes.csv").is_file() for row in manifest["rows"]]
    lost = any(
        not here and (row.get("group", ""), row["name"]) in kept
        for row, here in zip(manifest["rows"], present, strict=True)
    )
    if lost and path.is_file():
        return path
    drawn = [row for row, here in zip(manifest["rows"], present, strict=True) if here]
    if not drawn:
        return None
    from learned_systems.ivg.training import plot_learning_curves

    runs, labels = [root / row["run"] for row in drawn], [row["name"] for row in drawn]
    return plot_learning_curves(runs, path, labels=labels)


def documented_cells(document: str, header: list[str]) -> dict[tuple[str, str], list[str]]:
    """Each row of the tables a document `render` wrote, by (group, row name): its cells
    spread over `header`, "–" in the columns its table left out (`markdown_table`). The
    tables end where the notes' first "## " heading starts; a table whose header is not
    part of `header` is not one of them."""
    found, group, columns = {}, "", None
    for line in document.splitlines():
        if line.startswith("## "):
            break
        if line.startswith("#"):
            group = line[4:].strip() if line.startswith("### ") else ""
            columns = None
        elif not line.startswith("|"):
            columns = None
        elif not line.startswith("|---"):
            cells = [cell.strip() for cell in line.strip().strip("|").split(" | ")]
            if columns is None:
                columns = [header.index(name) if name in header else None for name in cells]
            elif len(cells) == len(columns) and columns[0] == 0 and None not in columns:
                spread = ["–"] * len(header)
                for column, cell in zip(columns, cells, strict=True):
                    spread[column] = cell
                found[(group, spread[0])] = spread
    return found


def render(manifest: dict, root: Path, curves: Path | None = None, kept: dict | None = None) -> str:
    """The document: title, introduction, the tables of the rows measured (one per `group`
    of rows, in the order the groups first appear, each under its heading; rows without a
    group come first, without one) and `curves`, a figure beside the document; the rows
    not run, and each row's commands. A row whose runs are missing keeps its measured
    cells in `kept` (the `documented_cells` of the document's earlier text) when it has
    them, its name and change as the manifest has them now."""
    row_cells, header, _ = TABLES[manifest["table"]]
    kept = kept or {}
    groups, missing = {}, []
    for row in manifest["rows"]:
        cells, key = row_cells(row, root), (row.get("group", ""), row["name"])
        if cells is None and key in kept:
            cells = [row["name"], row["change"], *kept[key][2:]]  # the manifest's words
        if cells:
            groups.setdefault(row.get("group", ""), []).append(cells)
        else:
            missing.append(f"{row['name']} ({row['group']})" if row.get("group") else row["name"])
    parts = [f"# {manifest['title']}", "", manifest.get("intro", "").strip(), ""]
    for group in sorted(groups, key=bool) or [""]:  # stable: the ungrouped rows first
        parts += [f"### {group}", ""] if group else []
        parts += [markdown_table(header, groups.get(group, [])), ""]
    if curves is not None:
        parts += [f"![learning curves]({curves.name})", ""]
    if missing:
        parts += [f"Not run yet (no run folder): {', '.join(missing)}.", ""]
    if manifest.get("notes"):
        parts += [manifest["notes"].strip(), ""]
    parts += ["## Commands", ""]
    for row in manifest["rows"]:
        parts += [f"**{row['name']}** ({row['change']}):", "", "```"]
        parts += [command.strip() for command in row["commands"]]
        parts += ["```", ""]
    return "\n".join(parts).rstrip() + "\n"


def main(argv=None) -> int:
    parser = script_parser(__doc__)
    parser.add_argument("manifest", type=Path, help="docs/results/NAME.yaml")
    parser.add_argument(
        "--root", type=Path, default=Path("."), help="where the run folders' paths start"
    )
    parser.add_argument("--out", type=Path, help="default: the manifest's path with .md")
    args = parser.parse_args(argv)
    try:
        manifest = read_manifest(args.manifest)
    except ManifestError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    out = args.out or args.manifest.with_suffix(".md")
    previous = out.read_text() if out.is_file() else ""
    kept = documented_cells(previous, TABLES[manifest["table"]][1])
    curves = None
    if manifest["table"] == "tabletop":
        curves = learning_curves(manifest, args.root, out.with_suffix(".png"), kept)
    out.write_text(render(manifest, args.root, curves, kept))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
