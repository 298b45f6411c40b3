"""scripts/arm_in_view.py: the camera's view of the wrist, counted."""

import importlib.util
import json
from pathlib import Path

import pytest

SCRIPT = Path(__file__).parents[1] / "scripts" / "arm_in_view.py"
spec = importlib.util.spec_from_file_location("arm_in_view_script", SCRIPT)
arm_in_view = importlib.util.module_from_spec(spec)
spec.loader.exec_module(arm_in_view)


def test_the_counts_add_up_and_the_tasks_are_counted(capsys):
    assert arm_in_view.main(["--configurations", "4", "--tasks", "2"]) == 0
    result = json.loads(capsys.readouterr().out)
    parts = result["in_view"] + result["on_border"] + result["too_small_or_hidden"]
    assert parts == pytest.approx(1.0) and result["configurations"] == 4
    assert result["tasks"]["of"] == 2 and 0 <= result["tasks"]["both_in_view"] <= 2
