"""scripts/results.py: a results document from a manifest and the run folders it names."""

import importlib.util
import json
from pathlib import Path

import pytest

SCRIPT = Path(__file__).parents[1] / "scripts" / "results.py"
spec = importlib.util.spec_from_file_location("results_script", SCRIPT)
results = importlib.util.module_from_spec(spec)
spec.loader.exec_module(results)


def servo_run(final_errors):
    return [
        {"final_error_deg": e, "success": max(map(abs, e)) < 2.5, "diverged": False}
        for e in final_errors
    ]


def write_row(root: Path, name: str) -> dict:
    train = root / "runs" / name
    (train / "servo").mkdir(parents=True)
    (train / "result.json").write_text(json.dumps({"best_flow_mse_cm2": 0.25}))
    servo = {
        "gn/none": servo_run([[0.1] * 7, [3.0] + [0.0] * 6]),
        "bp/none": servo_run([[10.0] * 7]),
        "sensitivity": {"encoded": [0.4, 0.3, 0.2, 0.2, 0.1, 0.05, 0.0], "cosine": [1.0] * 7},
    }
    (train / "servo" / "results.json").write_text(json.dumps(servo))
    geometry = {
        "center_offset_m": {"upper": 0.1, "lower_forearm": 0.5, "hand": None},
        "rotation_recovered": {
            "right_s0": [None, 0.8, 0.6, 0.9],
            "right_w0": [None, None, 0.1, 0.2],
            "right_w1": [None, None, None, None],
        },
    }
    (train / "geometry.json").write_text(json.dumps({"pose_geometry": {"net": geometry}}))
    return {
        "name": name,
        "change": f"{name} change",
        "commands": [f"python scripts/train.py --out runs/{name}"],
        "train_run": f"runs/{name}",
        "servo_run": f"runs/{name}/servo",
        "geometry": f"runs/{name}/geometry.json",
    }


def test_the_document_tabulates_measured_rows_and_lists_the_missing(tmp_path):
    manifest = {
        "title": "T",
        "intro": "why",
        "rows": [
            write_row(tmp_path, "a"),
            {
                "name": "b",
                "change": "never run",
                "commands": ["x"],
                "train_run": "runs/b",
                "servo_run": "runs/b/servo",
            },
        ],
    }
    path = tmp_path / "m.yaml"
    path.write_text(json.dumps(manifest))  # JSON is YAML
    assert results.main([str(path), "--root", str(tmp_path)]) == 0
    text = (tmp_path / "m.md").read_text()
    row = next(line for line in text.splitlines() if line.startswith("| a |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells[2] == "0.250"
    assert cells[3] == "0.400 0.300 0.200 0.200 0.100 0.050"
    assert cells[4] == "0.25 / 0.12"  # w0/s0, w1/s0
    assert cells[6] == "0.80 / 0.15 / –"  # medians over the links each joint turns
    assert cells[7] == "0.50 / –"  # the last two links' pose centres
    # GN: one task within 2.5 deg on every joint, one not; mean of the per-task means
    assert cells[8].startswith("1/2, 0.26 ± 0.16")
    assert "Not run yet (no run folder): b." in text
    assert "encoder bound" not in text  # no row measured it: the column is left out
    assert "python scripts/train.py --out runs/a" in text
    # a row may read one perturbation of the servo run
    perturbed = {**write_row(tmp_path, "c"), "perturbation": "occlusion"}
    servo = json.loads((tmp_path / "runs/c/servo/results.json").read_text())
    servo["gn/occlusion"] = servo_run([[0.0] * 7])
    (tmp_path / "runs/c/servo/results.json").write_text(json.dumps(servo))
    cells = results.pose_space_row(perturbed, tmp_path)
    assert cells[8].startswith("1/1, 0.00") and cells[9] == "–"


def test_grouped_rows_get_their_own_table_under_their_heading(tmp_path):
    grouped = {**write_row(tmp_path, "g"), "group": "Another controller"}
    manifest = {"title": "T", "table": "pose_space", "rows": [grouped, write_row(tmp_path, "a")]}
    lines = results.render(manifest, tmp_path).splitlines()
    heading = lines.index("### Another controller")
    rows = [i for i, line in enumerate(lines) if line.startswith(("| a |", "| g |"))]
    assert [lines[i][:5] for i in rows] == ["| a |", "| g |"]  # the ungrouped table first
    assert rows[0] < heading < rows[1]
    assert sum(line.startswith("| row |") for line in lines) == 2  # one header per table


def test_a_row_whose_run_folders_are_gone_keeps_the_cells_the_document_had(tmp_path):
    """Rewriting a document where the run folders are absent (a fresh checkout) keeps each
    measured row, grouped ones under their heading, in the columns its table had; a row
    measured neither here nor before is listed as not run."""
    import shutil

    grouped = {**write_row(tmp_path, "g"), "group": "Another controller"}
    rows = [write_row(tmp_path, "a"), grouped]
    first = results.render({"title": "T", "table": "pose_space", "rows": rows}, tmp_path)
    shutil.rmtree(tmp_path / "runs")
    never = {**rows[0], "name": "n"}
    manifest = {"title": "T", "table": "pose_space", "rows": [*rows, never]}
    kept = results.documented_cells(first, results.POSE_SPACE_HEADER)
    again = results.render(manifest, tmp_path, kept=kept)
    tables = [line for line in again.splitlines() if line.startswith("|")]
    assert tables == [line for line in first.splitlines() if line.startswith("|")]
    reworded = {**rows[0], "change": "said anew"}  # the manifest's words, the measured cells
    manifest = {"title": "T", "table": "pose_space", "rows": [reworded]}
    line = next(
        line
        for line in results.render(manifest, tmp_path, kept=kept).splitlines()
        if line.startswith("| a |")
    )
    assert line.startswith("| a | said anew | 0.250 |")
    assert "Not run yet (no run folder): n." in again
    assert kept[("", "a")][2] == "0.250" and kept[("", "a")][-1] == "–"  # a column left out
    assert set(kept) == {("", "a"), ("Another controller", "g")}


@pytest.mark.parametrize(
    "content, message",
    [("rows: 3", "a list 'rows'"), ("[1, 2]", "a list 'rows'"), ("rows: [{name: x}]", "lacks")],
)
def test_a_bad_manifest_is_refused_with_exit_code_2(tmp_path, capsys, content, message):
    path = tmp_path / "m.yaml"
    path.write_text(content)
    assert results.main([str(path)]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "m.md").exists()


def test_a_tabletop_document_tabulates_each_agents_run_and_draws_their_curves(tmp_path):
    run = tmp_path / "runs" / "mpo"
    (run / "eval").mkdir(parents=True)
    config = {"agent": "mpo", "policy_horizon": 5, "pixels": False}
    (run / "config.json").write_text(json.dumps({"spec": {"task": "Lift-R", "config": config}}))
    lines = ["episode,actor,task,return,steps,env_steps,wall_time,version,failure"]
    lines += [f"{k},0,0,{k},200,{200 * k},{60 * k},0," for k in range(1, 61)]
    (run / "episodes.csv").write_text("\n".join(lines) + "\n")
    (run / "metrics.csv").write_text("updates,env_steps\n25,100\n11975,12000\n")
    (run / "eval" / "results.json").write_text(json.dumps({"mean": 300.0, "std": 10.0}))
    (run / "eval" / "eval.csv").write_text(
        "seed,steps,return,final_reward,failure\n1,200,310,2.0,\n2,200,290,1.5,\n"
    )
    for folder, mean, finals in (
        ("eval_best", 320.0, (1.8, 0.2)),
        ("eval_sampled", 250.0, (1.9, 1.6)),
    ):
        (run / folder).mkdir()  # train_ivg.py --eval-every; evaluate_policy.py --sample
        (run / folder / "results.json").write_text(json.dumps({"mean": mean, "std": 5.0}))
        lines = [f"{k},200,{mean},{final}," for k, final in enumerate(finals)]
        (run / folder / "eval.csv").write_text(
            "\n".join(["seed,steps,return,final_reward,failure", *lines]) + "\n"
        )
    manifest = {
        "title": "T",
        "table": "tabletop",
        "rows": [
            {"name": "MPO-State", "change": "state", "commands": ["x"], "run": "runs/mpo"},
            {"name": "IVG(5)", "change": "state", "commands": ["y"], "run": "runs/ivg"},
        ],
    }
    path = tmp_path / "m.yaml"
    path.write_text(json.dumps(manifest))
    assert results.main([str(path), "--root", str(tmp_path)]) == 0
    text = (tmp_path / "m.md").read_text()
    row = next(line for line in text.splitlines() if line.startswith("| MPO-State |"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    # 12,000 steps, 11,975 updates, 60 min, mean of episodes 11-60 = 35.5, two greedy
    # episodes of which one ends above the lifted reward (1.5 is still on the table), the
    # best evaluated policy's two (one lifts) and two sampled episodes that both do
    assert cells[2:] == [
        *("12,000", "11,975", "60", "35.5"),
        *("300.0 ± 10.0", "1/2", "320.0 ± 5.0", "1/2", "250.0 ± 5.0", "2/2"),
    ]
    assert "Not run yet (no run folder): IVG(5)." in text
    assert "![learning curves](m.png)" in text and (tmp_path / "m.png").stat().st_size > 0
    # rewritten without the run folder, the row and the figure that drew it both stay
    drawn = (tmp_path / "m.png").read_bytes()
    (run / "episodes.csv").rename(run / "moved.csv")
    assert results.main([str(path), "--root", str(tmp_path)]) == 0
    assert (tmp_path / "m.md").read_text() == text and (tmp_path / "m.png").read_bytes() == drawn


def test_a_flow_document_puts_each_model_beside_the_thesis(tmp_path):
    report = {
        "flow": {"se3net_ja": {"flow_mse_cm2": 0.5, "flow_rmse_cm": 0.7}},
        "timing": {"se3net_ja": {"train_seconds": 600.0}},
    }
    (tmp_path / "eval.json").write_text(json.dumps(report))
    rows = [
        {"name": "SE3-Nets +JA", "change": "c", "commands": ["x"], "report": "eval.json"},
        {"name": "Flow", "change": "c", "commands": ["y"], "report": "eval.json"},
    ]
    rows[0]["model"], rows[1]["model"] = "se3net_ja", "flow"
    manifest = {"title": "T", "table": "flow", "rows": rows}
    text = results.render(manifest, tmp_path)
    line = next(line for line in text.splitlines() if line.startswith("| SE3-Nets +JA |"))
    # ours, the thesis's Table 3.1 (0.012) and the minutes; Table 2.1 has no +JA row, and
    # a column no row fills is left out
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert cells[2:] == ["0.500", "0.700", "0.012", "10"] and "Table 2.1" not in text
    assert "Not run yet (no run folder): Flow." in text  # the report lacks that model


def test_a_cartpole_document_puts_each_model_beside_table_3_3(tmp_path):
    run = {"rollouts": [20000, 30], "control_hz": 17.0, "balanced": True}
    found = {"linear": [{**run, "average_cost": 0.02}, {**run, "average_cost": 0.04}]}
    found["linear"][1]["balanced"] = False
    (tmp_path / "mppi").mkdir()
    (tmp_path / "mppi" / "results.json").write_text(json.dumps(found))
    rows = [
        {"name": "Linear", "change": "c", "commands": ["x"], "run": "mppi", "model": "linear"},
        {"name": "GT", "change": "c", "commands": ["x"], "run": "mppi", "model": "ground_truth"},
    ]
    text = results.render({"title": "T", "table": "cartpole", "rows": rows}, tmp_path)
    line = next(line for line in text.splitlines() if line.startswith("| Linear |"))
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert cells[2:] == ["20000 x 30", "0.03 ± 0.01", "1/2", "17.0", "20000 x 8, 0.37, 36 Hz"]
    assert "Not run yet (no run folder): GT." in text


def test_a_servo_document_gives_each_controller_under_each_perturbation(tmp_path):
    gn = servo_run([[0.5] * 7, [1.0] * 5 + [2.0, 0.0], [4.0] * 7])
    gn[2]["diverged"] = True
    for run, hz in zip(gn, (30.0, 40.0, 35.0), strict=True):
        run["loop_hz"] = hz
    (tmp_path / "bench").mkdir()
    (tmp_path / "bench" / "results.json").write_text(json.dumps({"gn/occlusion": gn}))
    rows = [
        {"name": "occluding block", "change": "c", "commands": ["x"], "perturbation": "occlusion"},
        {"name": "none", "change": "c", "commands": ["x"]},
    ]
    for row in rows:
        row["servo_run"], row["controller"] = "bench", "gn"
    text = results.render({"title": "T", "table": "servo", "rows": rows}, tmp_path)
    line = next(line for line in text.splitlines() if line.startswith("| occluding block |"))
    cells = [c.strip() for c in line.strip("|").split("|")]
    # per-task means 0.5, 1.0 and 4.0: mean 1.83, sd 1.55; w0 (0.5 + 1 + 4)/3, w1 (0.5 + 2 + 4)/3
    assert cells[2:] == ["2/3", "1.83 ± 1.55", "1.8 / 2.2", "1", "35.0 (30.0-40.0)"]
    assert "Not run yet (no run folder): none." in text
