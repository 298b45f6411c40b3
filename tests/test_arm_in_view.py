"""scripts/arm_in_view.py: the camera's view of the wrist, counted."""

import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

SCRIPT = Path(__file__).parents[1] / "scripts" / "arm_in_view.py"
spec = importlib.util.spec_from_file_location("arm_in_view_script", SCRIPT)
arm_in_view = importlib.util.module_from_spec(spec)
spec.loader.exec_module(arm_in_view)


def test_a_camera_looking_at_a_point_has_it_on_its_optical_axis_and_its_image_upright():
    X = arm_in_view.looking_at([2.0, 1.0, 2.0], [0.0, 0.0, 1.0])
    aim_in_camera = X.inverse() @ np.array([0.0, 0.0, 1.0])
    np.testing.assert_allclose(aim_in_camera[:2], 0.0, atol=1e-12)  # straight ahead (+z)
    assert aim_in_camera[2] == pytest.approx(np.sqrt(6.0))  # its distance
    R = X.rotation().matrix()
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert R[2, 0] == pytest.approx(0.0)  # image x (right) is horizontal
    assert R[2, 1] < 0  # image y (down) points down in the world
    with pytest.raises(ValueError, match="straight up or down"):
        arm_in_view.looking_at([0.0, 0.0, 2.0], [0.0, 0.0, 1.0])


def test_the_counts_add_up_and_the_tasks_are_counted(capsys):
    assert arm_in_view.main(["--configurations", "4", "--tasks", "2"]) == 0
    result = json.loads(capsys.readouterr().out)
    parts = result["in_view"] + result["on_border"] + result["too_small_or_hidden"]
    assert parts == pytest.approx(1.0) and result["configurations"] == 4
    assert result["tasks"]["of"] == 2 and 0 <= result["tasks"]["both_in_view"] <= 2
