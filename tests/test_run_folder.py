"""The run-folder contract every training loop follows."""

import json

import pytest

from learned_systems.common.run_folder import (
    RunFolder,
    RunFolderError,
    finish_run,
    read_csv,
    run_folder_problem,
)


def test_a_new_folder_is_made_only_when_its_config_is_written(tmp_path):
    run = RunFolder(tmp_path / "run")
    assert not run.path.exists() and not run.resuming
    run.write_config({"lr": 1e-3, "out": tmp_path})
    assert (tmp_path / "run" / "config.json").read_text().count("lr") == 1


def test_a_folder_holding_a_run_is_refused_unless_resumed_and_the_reverse(tmp_path):
    with pytest.raises(RunFolderError, match="no checkpoints/last.pt"):
        RunFolder(tmp_path / "run", resume=True)
    last = tmp_path / "run" / "checkpoints" / "last.pt"
    last.parent.mkdir(parents=True)
    last.write_bytes(b"x")
    with pytest.raises(RunFolderError, match="already holds a run"):
        RunFolder(tmp_path / "run")
    assert RunFolder(tmp_path / "run", resume=True).resuming
    assert run_folder_problem(tmp_path / "run", resume=False).startswith("--out: ")
    assert run_folder_problem(tmp_path / "other", resume=True).startswith("--resume: ")
    assert run_folder_problem(tmp_path / "other", resume=False) is None


def test_a_file_is_no_run_folder(tmp_path):
    (tmp_path / "file").write_text("")
    with pytest.raises(RunFolderError, match="is a file"):
        RunFolder(tmp_path / "file")


def test_a_resumed_log_drops_the_rows_after_its_checkpoint(tmp_path):
    log = RunFolder(tmp_path).log("metrics.csv", ["step", "loss"], "step", 0)
    for step in range(1, 6):
        log.write({"step": step, "loss": 1 / step})
    log.close()
    (tmp_path / "checkpoints").mkdir()
    (tmp_path / "checkpoints" / "last.pt").write_bytes(b"x")  # a checkpoint at step 3
    resumed = RunFolder(tmp_path, resume=True).log("metrics.csv", ["step", "loss"], "step", 3)
    resumed.write({"step": 4, "loss": 0.2})
    resumed.close()
    assert [row["step"] for row in read_csv(tmp_path / "metrics.csv")] == ["1", "2", "3", "4"]
    (tmp_path / "checkpoints" / "last.pt").unlink()  # a new run in the folder
    fresh = RunFolder(tmp_path).log("metrics.csv", ["step", "loss"], "step", 0)
    fresh.close()
    assert read_csv(tmp_path / "metrics.csv") == []


def test_results_are_written_whole_with_null_for_non_finite_and_read_back(tmp_path):
    from learned_systems.common.run_folder import read_results, write_results

    path = write_results(tmp_path / "run", {"mse": 0.5, "residual": [1.0, float("nan")]})
    assert path.name == "results.json" and not list(path.parent.glob(".*partial"))
    assert json.loads(path.read_text()) == {"mse": 0.5, "residual": [1.0, None]}
    assert read_results(tmp_path / "run") == {"mse": 0.5, "residual": [1.0, None]}
    assert read_results(tmp_path / "none") is None
    legacy = tmp_path / "old"  # a run written when training runs named it result.json
    legacy.mkdir()
    (legacy / "result.json").write_text(json.dumps({"train_seconds": 3.0}))
    assert read_results(legacy) == {"train_seconds": 3.0}


def test_a_script_ends_with_results_json_its_json_copy_and_the_folder_named(tmp_path, capsys):
    run, copy = tmp_path / "run", tmp_path / "elsewhere" / "copy.json"
    finish_run(run, {"error": float("nan"), "tasks": 3}, json_path=copy)
    assert json.loads((run / "results.json").read_text()) == {"error": None, "tasks": 3}
    assert copy.read_text() == (run / "results.json").read_text()
    assert capsys.readouterr().out == f"run folder: {run}\n"
    finish_run(None, {"tasks": 4}, json_path=copy)  # no run folder: the --json copy alone
    assert json.loads(copy.read_text()) == {"tasks": 4} and capsys.readouterr().out == ""
