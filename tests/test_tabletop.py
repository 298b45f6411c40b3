"""The Sawyer tabletop environment: end-effector actions, grasping, tasks, rewards in the
diagram, errors, the gymnasium adapter and the MCAP log."""

import numpy as np
import pytest
from pydrake.math import RigidTransform

from diagrams.tabletop.env import TabletopEnv, check_action
from diagrams.tabletop.policies import ScriptedPolicy
from diagrams.tabletop.scene import (
    TABLE_HEIGHT,
    TabletopConfig,
    gripper_down,
    solve_tcp_pose,
    tcp_yaw,
)
from diagrams.tabletop.tasks import REWARD_CHANNELS


@pytest.fixture(scope="module")
def lift_env():
    return TabletopEnv("Lift-R", cameras=False)


def run_scripted(env, seed, steps=200):
    policy = ScriptedPolicy(env.task)
    env.reset(seed=seed)
    heights, grasps = [], []
    for _ in range(steps):
        result = env.step(policy(env))
        state = env.scene_state()
        heights.append(state.lift_height("red_cube"))
        grasps.append(state.grasp)
        if result.terminated or result.truncated:
            break
    return np.array(heights), np.array(grasps), result


def test_tcp_yaw_inverts_gripper_down():
    for yaw in np.linspace(-3.1, 3.1, 13):
        assert tcp_yaw(gripper_down(yaw)) == pytest.approx(yaw)
        assert gripper_down(yaw).matrix()[:, 2] == pytest.approx([0, 0, -1])


def test_reset_places_objects_on_the_work_area_and_the_hand_above(lift_env):
    config = lift_env.config
    for seed in range(3):
        lift_env.reset(seed=seed)
        state = lift_env.true_state()
        centre, half = np.array(config.work_area_center), np.array(config.work_area_size) / 2
        for position in state.positions.values():
            assert np.all(np.abs(position[:2] - centre) <= half)
            assert position[2] == pytest.approx(TABLE_HEIGHT + 0.025, abs=2e-3)
        red, blue = state.positions["red_cube"], state.positions["blue_cube"]
        assert np.linalg.norm(red[:2] - blue[:2]) >= config.object_separation
        low, high = config.hand_height
        assert low - 2e-3 <= state.tcp[2] - TABLE_HEIGHT <= high + 2e-3
        assert state.finger_opening == pytest.approx(0.0425, abs=1e-4)
    a = lift_env.reset(seed=7)["features"]
    b = lift_env.reset(seed=7)["features"]
    assert np.array_equal(a, b)


def test_tcp_ik_leaves_the_context_alone_and_every_start_is_reachable(lift_env):
    # Drake's IK evaluates in the context it is given: a failed solve used to leave its
    # last iterate there, the next tries started from it, and a reset could fail.
    plant, context = lift_env.plant, lift_env._plant_context
    lift_env.reset(seed=0)
    before = plant.GetPositions(context).copy()
    unreachable = RigidTransform(gripper_down(0.0), [2.0, 0.0, 0.9])
    assert solve_tcp_pose(plant, context, unreachable) is None
    np.testing.assert_array_equal(plant.GetPositions(context), before)
    reachable = RigidTransform(gripper_down(0.0), [0.65, 0.0, 0.9])
    assert solve_tcp_pose(plant, context, reachable) is not None
    np.testing.assert_array_equal(plant.GetPositions(context), before)
    lift_env.reset(seed=1815655709)  # failed before (an IVG actor's 69th episode)


def test_resting_cubes_stay_put_for_ten_seconds_and_a_dropped_cube_does_not_bounce(lift_env):
    # the trap of PITFALLS.md: at a 10 ms step, point contact lets a resting cube drift
    lift_env.reset(seed=0)
    before = lift_env.true_state()
    for _ in range(200):
        lift_env.step(np.zeros(5))
    after = lift_env.true_state()
    for name in before.positions:
        assert np.linalg.norm(after.positions[name] - before.positions[name]) < 1e-3
        yaw_change = (after.yaws[name] - before.yaws[name] + np.pi) % (2 * np.pi) - np.pi
        assert abs(yaw_change) < np.radians(1.0)
    # dropped from 5 cm it lands where it fell, and never rises above where it started
    lift_env.reset(seed=0)
    plant, context = lift_env.plant, lift_env._plant_context
    red = plant.GetBodyByName("red_cube")
    X = plant.GetFreeBodyPose(context, red)
    plant.SetFreeBodyPose(
        context, red, RigidTransform(X.rotation(), X.translation() + [0, 0, 0.05])
    )
    heights = []
    for _ in range(40):
        assert lift_env.step(np.zeros(5)).failure is None
        heights.append(lift_env.true_state().positions["red_cube"][2])
    landed = lift_env.true_state().positions["red_cube"]
    assert np.linalg.norm(landed[:2] - X.translation()[:2]) < 3e-3
    assert max(heights) < X.translation()[2] + 0.05
    assert landed[2] == pytest.approx(X.translation()[2], abs=1e-3)


def test_translation_actions_move_the_tcp_at_the_configured_speed_and_stop_at_the_workspace(
    lift_env,
):
    config = lift_env.config
    lift_env.reset(seed=1)
    start = lift_env.true_state().tcp
    for _ in range(4):
        lift_env.step([0.5, 0, 0, 0, 0])
    moved = lift_env.true_state().tcp - start
    # 4 steps of 50 ms at 0.5 · max speed, less the PD tracking lag of about one step
    expected = 0.5 * config.max_tcp_speed * 0.2
    assert 0.6 * expected < moved[0] < 1.1 * expected
    assert abs(moved[1]) < 0.1 * expected and abs(moved[2]) < 0.1 * expected
    for _ in range(60):
        lift_env.step([0, 0, 1, 0, 0])
    tcp = lift_env.true_state().tcp
    assert tcp[2] <= config.workspace_upper[2] + 0.01
    arm = lift_env.plant.GetPositions(lift_env._plant_context)[:7]
    joints = [lift_env.plant.GetJointByName(f"right_j{i}") for i in range(7)]
    assert all(
        j.position_lower_limits()[0] <= q <= j.position_upper_limits()[0]
        for j, q in zip(joints, arm, strict=True)
    )


def test_wrist_action_turns_the_gripper_about_vertical(lift_env):
    lift_env.reset(seed=2)
    yaw = lift_env.true_state().tcp_yaw
    for _ in range(4):
        lift_env.step([0, 0, 0, 0, 0.5])
    turned = (lift_env.true_state().tcp_yaw - yaw + np.pi) % (2 * np.pi) - np.pi
    expected = 0.5 * lift_env.config.max_wrist_rate * 0.2
    assert 0.6 * expected < turned < 1.1 * expected


@pytest.mark.slow
def test_scripted_controller_lifts_the_red_cube_in_9_of_10_episodes_and_the_grasp_holds(lift_env):
    lifted = 0
    for seed in range(10):
        heights, grasps, result = run_scripted(lift_env, seed)
        assert result.failure is None
        if heights[-1] > 0.10 and grasps[-1]:
            lifted += 1
            # held for the last 5 s (100 steps): no slip beyond 3 mm, grasp never lost
            assert np.ptp(heights[-100:]) < 3e-3
            assert grasps[-100:].all()
            assert result.rewards[0] == pytest.approx(2.0, abs=0.05)  # LIFT at its maximum
    assert lifted >= 9


def test_grasp_sensor_fires_only_with_both_fingers_on_the_cube(lift_env):
    policy = ScriptedPolicy(lift_env.task)
    lift_env.reset(seed=3)
    grasped_body = lift_env.diagram.GetOutputPort("grasped_body")
    assert lift_env.true_state().grasp is False
    for _ in range(120):
        lift_env.step(policy(lift_env))
        if policy.phase == "lift":
            break
    red = int(lift_env.plant.GetBodyByName("red_cube").index())
    assert lift_env.true_state().grasp
    assert grasped_body.Eval(lift_env.context)[0] == red
    for _ in range(15):
        lift_env.step([0, 0, 0, -1, 0])  # open
    assert not lift_env.true_state().grasp
    assert grasped_body.Eval(lift_env.context)[0] == -1


def test_reward_system_matches_the_pure_functions(lift_env):
    lift_env.reset(seed=4)
    result = lift_env.step([0, 0, -0.5, 0, 0])
    state = lift_env.scene_state()
    assert result.rewards[0] == pytest.approx(REWARD_CHANNELS["lift_red"](state))
    assert result.terms["reach_red_cube"] == pytest.approx(REWARD_CHANNELS["reach_red"](state))


def test_bad_actions_fail_clearly_and_leave_the_episode_running(lift_env):
    lift_env.reset(seed=0)
    with pytest.raises(ValueError, match=r"in \[-1, 1\]"):
        lift_env.step([0, 0, 1.5, 0, 0])
    with pytest.raises(ValueError, match="non-finite"):
        lift_env.step([0, np.nan, 0, 0, 0])
    with pytest.raises(ValueError, match="5 entries"):
        lift_env.step([0, 0, 0])
    assert lift_env.step(np.zeros(5)).failure is None
    assert check_action([1.0, -1.0, 0, 0, 0]).dtype == float


def test_an_unstable_step_ends_the_episode_and_stepping_on_is_refused(lift_env):
    lift_env.reset(seed=0)
    plant, context = lift_env.plant, lift_env._plant_context
    red = plant.GetBodyByName("red_cube")
    v = plant.GetVelocities(context)
    start = red.floating_velocities_start_in_v()
    v[start + 3 : start + 6] = [0.0, 0.0, 1e4]  # a 10 km/s cube
    plant.SetVelocities(context, v)
    result = lift_env.step(np.zeros(5))
    assert result.terminated and "unstable" in result.failure
    with pytest.raises(RuntimeError, match="reset"):
        lift_env.step(np.zeros(5))


def test_step_before_reset_is_refused():
    env = TabletopEnv("Lift-B", cameras=False)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(5))


def test_delayed_proprioception_lags_two_control_steps():
    env = TabletopEnv("Stack-R-Delayed", cameras=False)
    observation = env.reset(seed=0)
    joints = [env.plant.GetJointByName(f"right_j{i}").position_start() for i in range(7)]
    truth = [env.plant.GetPositions(env._plant_context)[joints]]
    seen = [observation["proprio"][:7]]
    for _ in range(6):
        seen.append(env.step([0.5, 0.5, 0, 0, 0.5]).observation["proprio"][:7])
        truth.append(env.plant.GetPositions(env._plant_context)[joints])
    for k in range(2, 7):
        assert seen[k] == pytest.approx(truth[k - 2], abs=1e-6)
    assert np.abs(seen[6] - truth[6]).max() > 1e-3


def test_cameras_see_the_cubes_and_the_colour_switch_paints_red_blue():
    env = TabletopEnv("Stack-R-ColourSwitch", TabletopConfig(image_size=32))
    observation = env.reset(seed=0)
    assert observation["images"].shape == (6, 32, 32) and observation["images"].dtype == np.uint8
    positions = env.plant.GetPositions(env._plant_context)

    def red_pixels(images):
        rgb = images.astype(int)
        return int(((rgb[..., 0] > 120) & (rgb[..., 1] < 60) & (rgb[..., 2] < 60)).sum())

    as_red = env.renderer.render(positions, red_looks_blue=False)
    as_blue = env.renderer.render(positions, red_looks_blue=True)
    assert red_pixels(as_red) > red_pixels(as_blue)
    switched = [env._red_looks_blue for _ in range(20) if env.step(np.zeros(5))]
    assert 0 < sum(switched) < len(switched)


def test_merged_render_geometry_looks_the_same_with_fewer_actors(lift_env):
    from pydrake.geometry import Role

    from diagrams.tabletop.scene import TabletopRenderer

    lift_env.reset(seed=5)
    positions = lift_env.plant.GetPositions(lift_env._plant_context)
    config, objects = lift_env.config, lift_env.task.objects
    merged = TabletopRenderer(config, objects, lift_env.plant)
    plain = TabletopRenderer(config, objects, lift_env.plant, merge_geometry=False)

    def actors(renderer):
        inspector = renderer._diagram.GetSubsystemByName("scene_graph").model_inspector()
        return len(inspector.GetAllGeometryIds(Role.kPerception))

    assert actors(merged) < actors(plain)
    a = merged.render(positions).astype(int)
    b = plain.render(positions).astype(int)
    # cylinders and spheres are tessellated differently: a few edge pixels differ
    assert np.mean(np.abs(a - b)) < 0.5
    assert np.mean(np.abs(a - b).max(axis=-1) > 40) < 0.005


def test_gymnasium_adapter_passes_the_env_checker_and_multitask_picks_the_channel():
    from gymnasium.utils.env_checker import check_env

    from diagrams.tabletop.gym import TabletopGymEnv

    env = TabletopGymEnv("Lift-R", config=TabletopConfig(image_size=16))
    check_env(env, skip_render_check=True)
    observation, _ = env.reset(seed=3)
    assert env.observation_space.contains(observation)
    assert env.render().shape == (16, 32, 3)
    multi = TabletopGymEnv("MultiTask", state_only=True)
    observation, _ = multi.reset(seed=0, options={"task_id": 2})
    assert observation["task_id"] == 2 and "images" not in observation
    _, reward, _, _, info = multi.step(np.zeros(5, np.float32))
    assert info["rewards"].shape == (5,) and reward == info["rewards"][2]
    with pytest.raises(ValueError, match="task_id"):
        multi.reset(options={"task_id": 5})


def test_gymnasium_make_builds_the_registered_env_with_the_episode_length():
    import gymnasium
    from gymnasium.utils.env_checker import check_env

    env = gymnasium.make(
        "diagrams.tabletop.gym:structdyn/Tabletop-v0", task="Lift-R", state_only=True
    )
    assert env.spec.max_episode_steps == 200 and env.unwrapped.render_mode is None
    check_env(env.unwrapped)  # the render check too: a state-only env renders nothing
    env.close()
    with pytest.raises(ValueError, match="needs the cameras"):
        gymnasium.make("structdyn/Tabletop-v0", state_only=True, render_mode="rgb_array")
    plain = gymnasium.make("structdyn/Tabletop-v0", state_only=True)  # registered by now
    assert plain.spec.id == "structdyn/Tabletop-v0"
    plain.close()


@pytest.mark.slow
def test_vector_env_steps_environments_in_separate_processes():
    from diagrams.tabletop.gym import make_vector_env

    with pytest.raises(ValueError, match="unknown task"):
        make_vector_env("Nope", 2)
    envs = make_vector_env("Lift-R", 2, state_only=True)
    try:
        observations, _ = envs.reset(seed=[0, 1])
        assert observations["proprio"].shape == (2, 17)
        assert not np.allclose(observations["features"][0], observations["features"][1])
        _, rewards, terminated, truncated, _ = envs.step(np.zeros((2, 5), np.float32))
        assert rewards.shape == (2,) and not terminated.any() and not truncated.any()
    finally:
        envs.close()


@pytest.mark.slow
def test_tabletop_script_writes_a_run_folder_with_an_mcap_log(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    from diagrams.logs.mcap_reader import LogReader

    script = Path(__file__).resolve().parent.parent / "scripts" / "tabletop.py"
    args = ["--task", "Lift-R", "--episodes", "1", "--episode-steps", "30", "--out", str(tmp_path)]
    result = subprocess.run([sys.executable, str(script), *args], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert "Lift-R" in result.stdout and "return" in result.stdout
    for name in ("config.json", "episodes.csv", "steps.csv", "rewards.png", "cameras.png"):
        assert (tmp_path / name).exists(), name
    log = LogReader(tmp_path / "Lift-R.mcap")
    topics = log.topics()
    assert topics["/camera_left/color"] == ("foxglove.RawImage", 31)
    assert topics["/camera_right/color"][1] == 31 and topics["/tabletop/proprio"][1] == 31
    assert topics["/tabletop/reward"][1] == topics["/tabletop/action"][1] == 30
    _, last = list(log.messages("/tabletop/reward"))[-1]
    assert set(last["terms"]) >= {"grasp", "reach_red_cube", "lift_red"}
    bad = subprocess.run(
        [sys.executable, str(script), "--task", "Lift-X"], capture_output=True, text=True
    )
    assert bad.returncode == 2 and "unknown task" in bad.stderr
