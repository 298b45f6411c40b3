"""The IVG rewards (thesis Appendix A.1) against values computed by hand."""

import numpy as np
import pytest

from diagrams.tabletop import rewards
from diagrams.tabletop.rewards import SceneState, linear, tolerance
from diagrams.tabletop.tasks import MATCH_TARGETS, REWARD_CHANNELS, TASKS, get_task

TABLE = 0.75
HALF = {"red_cube": 0.025, "blue_cube": 0.025}


def scene(
    red=(0.6, 0.1, TABLE + 0.025),
    blue=(0.6, -0.1, TABLE + 0.025),
    tcp=None,
    grasp=False,
    blue_velocity=(0, 0, 0),
):
    positions = {"red_cube": np.array(red, float), "blue_cube": np.array(blue, float)}
    return SceneState(
        tcp=np.array(tcp if tcp is not None else (0.6, 0.0, 1.0), float),
        positions=positions,
        velocities={"red_cube": np.zeros(3), "blue_cube": np.array(blue_velocity, float)},
        grasp=grasp,
        table_height=TABLE,
        half_heights=HALF,
    )


def test_tolerance_inside_bound_at_margin_and_far():
    assert tolerance(0.0, 0.02, 0.15) == 1.0
    assert tolerance(-0.019, 0.02, 0.15) == 1.0  # |v| counts
    # at |v| = r the value is 1 - tanh²(atanh(√0.95)) = 1 - 0.95
    assert tolerance(0.15, 0.02, 0.15) == pytest.approx(0.05)
    # just outside the bound, A.1 as written: 1 - tanh²(atanh(√0.95) · 0.02 / 0.15)
    # = 1 - tanh²(2.1783 · 0.1333) = 1 - 0.2826² = 0.9201
    assert tolerance(0.02, 0.02, 0.15) == pytest.approx(0.9201, abs=1e-4)
    assert tolerance(1.5, 0.02, 0.15) < 1e-7
    assert tolerance(0.5, 0.02, 0.0) == 0.0  # zero margin: a step


def test_linear_clips_and_interpolates():
    assert linear(0.01, 0.03, 0.10) == 0.0
    assert linear(0.2, 0.03, 0.10) == 1.0
    assert linear(0.065, 0.03, 0.10) == pytest.approx(0.5)


def test_height_is_measured_from_the_table_to_the_bottom():
    resting = scene()
    assert resting.lift_height("red_cube") == pytest.approx(0.0)
    assert rewards.height(resting, "red_cube") == 0.0
    lifted = scene(red=(0.6, 0.1, TABLE + 0.025 + 0.065))
    assert rewards.height(lifted, "red_cube") == pytest.approx(0.5)
    assert rewards.height(scene(red=(0.6, 0.1, TABLE + 0.3)), "red_cube") == 1.0


def test_lift_reaches_two_only_when_reached_grasped_and_lifted():
    held_high = (0.6, 0.1, TABLE + 0.025 + 0.12)
    assert rewards.lift(scene(red=held_high, tcp=held_high, grasp=True), "red_cube") == 2.0
    assert rewards.lift(scene(red=held_high, tcp=held_high), "red_cube") == 1.5  # no grasp
    resting = scene(tcp=(0.6, 0.1, TABLE + 0.025))
    assert rewards.lift(resting, "red_cube") == 1.0  # reached only
    rng = np.random.default_rng(0)
    for _ in range(200):
        s = scene(
            red=rng.uniform([0.4, -0.3, TABLE], [0.9, 0.3, TABLE + 0.4]),
            tcp=rng.uniform([0.4, -0.3, TABLE], [0.9, 0.3, TABLE + 0.4]),
            grasp=bool(rng.integers(2)),
        )
        assert 0.0 <= rewards.lift(s, "red_cube") <= 2.0


def test_stack_switches_from_lift_to_stacked_at_height_0_8():
    # HEIGHT = 0.8 at a lift of 0.03 + 0.8 · 0.07 = 0.086 m
    below = TABLE + 0.025 + 0.0855
    above_switch = TABLE + 0.025 + 0.0865
    s = scene(red=(0.6, -0.1, below), tcp=(0.6, -0.1, below), grasp=True)
    assert rewards.stack(s, "red_cube", "blue_cube") == pytest.approx(rewards.lift(s, "red_cube"))
    grasped = scene(red=(0.6, -0.1, above_switch), tcp=(0.6, -0.1, above_switch), grasp=True)
    assert rewards.stack(grasped, "red_cube", "blue_cube") == 0.0  # NOTGRASP = 0
    released = scene(red=(0.6, -0.1, above_switch))
    expected = tolerance(above_switch - (TABLE + 0.075), 0.02, 0.15) * rewards.height(
        released, "red_cube"
    )
    assert rewards.stack(released, "red_cube", "blue_cube") == pytest.approx(expected)


def test_above_is_one_times_height_when_right_on_top():
    on_top = scene(red=(0.6, -0.1, TABLE + 0.075))
    assert rewards.above(on_top, "red_cube", "blue_cube") == pytest.approx(
        rewards.height(on_top, "red_cube")
    )


def test_match_positions_and_move():
    at_targets = scene(red=MATCH_TARGETS["red_cube"], blue=MATCH_TARGETS["blue_cube"])
    assert rewards.match_positions(at_targets, MATCH_TARGETS) == 2.0
    far = scene(red=(0.8, -0.25, TABLE + 0.025), blue=(0.8, 0.25, TABLE + 0.025))
    assert rewards.match_positions(far, MATCH_TARGETS) < 0.1
    assert rewards.move(scene(), "blue_cube") == 0.0
    assert rewards.move(scene(blue_velocity=(0.03, 0.04, 0)), "blue_cube") == pytest.approx(0.5)
    assert rewards.move(scene(blue_velocity=(1, 0, 0)), "blue_cube") == 1.0


def test_tasks_name_known_channels_and_unknown_names_fail_clearly():
    for task in TASKS.values():
        assert task.channels and all(c in REWARD_CHANNELS for c in task.channels)
    assert len(get_task("MultiTask").channels) == 5
    assert get_task("Lift-R-YellowBall").objects == ["red_cube", "blue_cube", "yellow_ball"]
    with pytest.raises(ValueError, match="unknown task 'Lift-X'.*Lift-R"):
        get_task("Lift-X")
