"""Data generation: limits, stored state, determinism, resume, bad shards; the Dataset."""

import dataclasses as dc
import json

import numpy as np
import pytest
import torch
from pydrake.math import RollPitchYaw, RotationMatrix
from pydrake.multibody.tree import BodyIndex

from diagrams.data.baxter import ArmMotion, arm_motion_bounds
from diagrams.data.common import CLUTTER_OBJECTS, ArmMotionConfig, DatasetConfig, sequence_rng
from diagrams.data.format import (
    DatasetError,
    depth_from_storage,
    depth_to_storage,
    read_meta,
    read_shard,
)
from diagrams.data.generation import generate_dataset, make_generator
from diagrams.sim.ground_truth import rigid_flow
from diagrams.sim.sensors import depth_to_organized_cloud
from learned_systems.flow.datasets import FlowPairs
from learned_systems.visuomotor.tasks import data_visual_variant

FRAMES = 12


def baxter_config(**changes) -> DatasetConfig:
    return DatasetConfig(frames_per_sequence=FRAMES, **changes)


@pytest.fixture(scope="module")
def baxter_generator():
    return make_generator(baxter_config(motion=ArmMotionConfig(kind="babbling", limit_margin=0.05)))


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("baxter")
    generate_dataset(baxter_config(), out, 5 * FRAMES, workers=1, progress=False)
    return out


def test_commands_respect_limits_and_integrate_to_the_positions(baxter_generator):
    g = baxter_generator
    dt = 1 / g.config.fps
    for index in range(4):
        s = g.sequence(index)
        q, u = s["joint_positions"], s["commands"]
        assert np.all(q >= g.lower - 1e-12) and np.all(q <= g.upper + 1e-12)
        limits = np.array([j.velocity_upper_limits()[0] for j in g.arm])
        assert np.all(np.abs(u) <= limits + 1e-9)
        np.testing.assert_allclose(q[1:], q[:-1] + dt * u[:-1], atol=1e-12)
        assert np.any(np.abs(u) > 0.4)  # babbling moves at 0.5-1.5 rad/s


def test_the_joint_box_is_the_limits_less_the_margin_within_the_range_of_the_center():
    lower, upper = np.array([-1.0, -2.0, 0.0]), np.array([1.0, 1.0, 2.0])
    center = np.array([0.0, -1.8, 1.0])
    low, high = arm_motion_bounds(ArmMotionConfig(limit_margin=0.5), lower, upper, center)
    np.testing.assert_allclose(low, [-0.5, -1.5, 0.5])
    np.testing.assert_allclose(high, [0.5, 0.5, 1.5])
    ranged = ArmMotionConfig(limit_margin=0.5, joint_range=0.4)
    low, high = arm_motion_bounds(ranged, lower, upper, center)
    np.testing.assert_allclose(low, [-0.4, -1.5, 0.6])
    np.testing.assert_allclose(high, [0.4, -1.4, 1.4])
    with pytest.raises(DatasetError, match="no room"):
        arm_motion_bounds(ranged, lower, upper, np.array([0.0, -2.0, 1.0]))
    with pytest.raises(DatasetError, match="joint_range must be positive"):
        baxter_config(motion=ArmMotionConfig(joint_range=0.0)).validate()


def test_a_joint_range_keeps_every_frame_near_the_initial_pose():
    g = make_generator(baxter_config(motion=ArmMotionConfig(joint_range=0.3)))
    center = np.array([g.scenario.initial_positions[j.name()] for j in g.arm])
    for index in range(3):
        q = g.sequence(index)["joint_positions"]
        assert np.all(np.abs(q - center) <= 0.3 + 1e-12)
        assert np.ptp(q, axis=0).max() > 0.05  # and it still moves


def test_stored_poses_match_the_plant_at_the_stored_joints(baxter_generator):
    g = baxter_generator
    s = g.sequence(7)
    plant = g.scene.plant
    context = plant.CreateDefaultContext()
    X_CW = s["X_CB"][0][0]  # the world body's pose in the camera frame
    for t in (0, FRAMES - 1):
        plant.SetPositions(context, g._full(s["joint_positions"][t]))
        for b in (9, 12, 15):
            X_WB = plant.EvalBodyPoseInWorld(context, plant.get_body(BodyIndex(b))).GetAsMatrix4()
            np.testing.assert_allclose(s["X_CB"][t][b], X_CW @ X_WB, atol=1e-9)


def test_a_link_that_does_not_move_has_zero_flow(baxter_generator):
    g = baxter_generator
    q = np.array([0.1, -0.5, 0.2, 1.0, 0.1, 1.0, 0.0])
    moved = q.copy()
    moved[5] += 0.2  # w1 only: labels 6 and 7 move, 1..5 stay
    depth, bodies, X_t = g.scene.render(g._full(q))
    _, _, X_tk = g.scene.render(g._full(moved))
    flow = rigid_flow(depth_to_organized_cloud(depth, g.scene.info), bodies.astype(int), X_t, X_tk)
    labels = np.array(g.meta().body_labels)[bodies]
    magnitude = np.linalg.norm(flow, axis=0)
    assert np.all(magnitude[(labels >= 1) & (labels <= 5)] == 0)
    assert np.all(magnitude[labels == 0] == 0)
    assert magnitude[labels == 7].min() > 0.005  # every wrist point moves


def test_depth_storage_is_exact_to_a_tenth_of_a_millimetre():
    depth = np.array([[0.5, 1.23456, 4.99999], [np.inf, 0.0, np.nan]], np.float32)
    restored = depth_from_storage(depth_to_storage(depth))
    np.testing.assert_allclose(restored[0], depth[0], atol=0.5e-4)
    np.testing.assert_array_equal(restored[1], 0.0)


def test_meta_and_splits_by_sequence(dataset):
    meta = read_meta(dataset)
    assert meta.num_frames == 5 * FRAMES and meta.num_pairs == 5 * (FRAMES - 2)
    assert meta.intrinsics == {"fx": 294.68, "fy": 294.68, "cx": 160.25, "cy": 120.25}
    assert meta.joint_names[0] == "right_s0" and meta.label_names["7"][0] == "baxter::right_wrist"
    splits = {
        s: {q.index for q in meta.sequences if q.split == s} for s in ("train", "val", "test")
    }
    assert set().union(*splits.values()) == set(range(5))
    assert sum(len(v) for v in splits.values()) == 5  # disjoint
    total = sum(len(FlowPairs(dataset, s)) for s in ("train", "val", "test"))
    assert total == len(FlowPairs(dataset, "all")) == meta.num_pairs


@pytest.mark.slow
def test_resume_after_an_interruption_gives_identical_shards(dataset, tmp_path, monkeypatch):
    from diagrams.data.baxter import BaxterGenerator

    original = BaxterGenerator.sequence

    def crash_at_three(self, index):
        if index == 3:
            raise KeyboardInterrupt
        return original(self, index)

    monkeypatch.setattr(BaxterGenerator, "sequence", crash_at_three)
    with pytest.raises(KeyboardInterrupt):
        generate_dataset(baxter_config(), tmp_path, 5 * FRAMES, progress=False)
    assert len(read_meta(tmp_path).sequences) == 3
    monkeypatch.setattr(BaxterGenerator, "sequence", original)
    generate_dataset(baxter_config(), tmp_path, 5 * FRAMES, workers=2, progress=False)
    for i in range(5):
        name = f"shards/seq_{i:05d}.npz"
        assert (tmp_path / name).read_bytes() == (dataset / name).read_bytes()


@pytest.mark.slow
def test_a_ray_worker_killed_mid_sequence_is_replaced_and_the_set_is_the_same(
    dataset, tmp_path, kill_ray_task
):
    killer = kill_ray_task("SequenceWorker.sequence")
    meta = generate_dataset(baxter_config(), tmp_path, 5 * FRAMES, workers=2, progress=False)
    assert killer.killed is not None  # a worker died while generating a sequence
    assert [s.index for s in meta.sequences] == list(range(5))
    for i in range(5):
        name = f"shards/seq_{i:05d}.npz"
        assert (tmp_path / name).read_bytes() == (dataset / name).read_bytes()


def test_other_settings_in_an_existing_folder_are_refused(dataset, tmp_path):
    with pytest.raises(DatasetError, match="other settings.*k"):
        generate_dataset(baxter_config(k=3), dataset, 5 * FRAMES, progress=False)
    ranged = baxter_config(motion=ArmMotionConfig(joint_range=0.5))
    with pytest.raises(DatasetError, match="other settings.*generator"):
        generate_dataset(ranged, dataset, 5 * FRAMES, progress=False)
    # a set written before motion.joint_range existed resumes with its default
    (tmp_path / "shards").mkdir()
    raw = json.loads((dataset / "meta.json").read_text())
    del raw["generator"]["motion"]["joint_range"]
    raw["sequences"] = []
    (tmp_path / "meta.json").write_text(json.dumps(raw))
    assert generate_dataset(baxter_config(), tmp_path, 1, progress=False).num_frames == FRAMES


def test_corrupted_truncated_and_mismatched_data_give_clear_errors(dataset, tmp_path):
    import shutil

    copy = tmp_path / "copy"
    shutil.copytree(dataset, copy)
    meta = read_meta(copy)
    shard = copy / meta.sequences[0].file
    data = bytearray(shard.read_bytes())
    data[len(data) // 2] ^= 0xFF
    shard.write_bytes(bytes(data))
    with pytest.raises(DatasetError, match="corrupted"):
        read_shard(shard, meta, meta.sequences[0])
    shard.write_bytes(bytes(data[: len(data) // 3]))
    with pytest.raises(DatasetError, match="truncated or corrupted"):
        read_shard(shard, meta)
    raw = json.loads((copy / "meta.json").read_text())
    raw["width"] = 640
    (copy / "meta.json").write_text(json.dumps(raw))
    with pytest.raises(DatasetError, match="depth is uint16.*meta.json says"):
        read_shard(copy / meta.sequences[1].file, read_meta(copy))
    raw["format_version"] = 99
    (copy / "meta.json").write_text(json.dumps(raw))
    with pytest.raises(DatasetError, match="format version 99"):
        read_meta(copy)
    with pytest.raises(DatasetError, match="does not exist"):
        read_meta(tmp_path / "nothing")


def test_dataset_items_at_a_lower_resolution(dataset):
    full = FlowPairs(dataset, "all")
    half = FlowPairs(dataset, "all", resolution=(120, 160))
    a, b = full[3], half[3]
    assert b["cloud"].shape == (3, 120, 160) and b["labels"].shape == (120, 160)
    torch.testing.assert_close(b["cloud"], a["cloud"][:, ::2, ::2])
    torch.testing.assert_close(b["true_flow"], a["true_flow"][:, ::2, ::2])
    assert torch.equal(b["visible"], a["visible"][::2, ::2])
    info = half.camera_info
    # served pixel j is stored pixel 2j, centred at 2j + 0.5: cx' = (cx - 0.5) / 2 + 0.5
    assert info.focal_x() == pytest.approx(294.68 / 2) and info.center_x() == pytest.approx(80.375)
    # the served cloud back-projects with the served intrinsics
    z = b["cloud"][2].numpy()
    np.testing.assert_allclose(depth_to_organized_cloud(z, info), b["cloud"].numpy(), atol=1e-6)
    with pytest.raises(DatasetError, match="does not divide"):
        FlowPairs(dataset, "all", resolution=(100, 160))


def test_control_is_the_mean_command_over_the_pair(dataset):
    data = FlowPairs(dataset, "all")
    meta = read_meta(dataset)
    shard = read_shard(dataset / meta.sequences[0].file, meta)
    item = data[4]
    expected = shard["commands"][4:6].mean(axis=0)
    np.testing.assert_allclose(item["control"].numpy(), expected, rtol=1e-6)
    q = shard["joint_positions"]
    np.testing.assert_allclose(expected, (q[6] - q[4]) / (2 / 30), atol=1e-9)


@pytest.mark.slow
def test_noise_options_change_inputs_or_targets_only(dataset):
    data = FlowPairs(dataset, "all")
    item = max(range(len(data)), key=lambda i: (data[i]["true_flow"].norm(dim=0) > 1e-3).sum())
    clean = data[item]
    noisy_depth = FlowPairs(dataset, "all", depth_noise="unscaled")[item]
    noisy_association = FlowPairs(dataset, "all", association_noise="9x9")[item]
    valid = clean["cloud"][2] > 0
    difference = (noisy_depth["cloud"][2] - clean["cloud"][2])[valid]
    assert 0.01 < difference.std().item() < 0.02  # σ = 1.5 cm
    torch.testing.assert_close(noisy_depth["true_flow"], clean["true_flow"])
    torch.testing.assert_close(noisy_association["cloud"], clean["cloud"])
    torch.testing.assert_close(noisy_association["true_flow"], clean["true_flow"])
    moving = clean["true_flow"].norm(dim=0) > 1e-3
    changed = (noisy_association["flow"] - clean["true_flow"]).norm(dim=0) > 1e-6
    assert changed[moving].float().mean() > 0.2
    with pytest.raises(DatasetError, match="depth_noise"):
        FlowPairs(dataset, "all", depth_noise="loud")


def test_flow_table_scores_association_noise_targets_against_the_true_flow(dataset):
    """The targets' flow MSE is the sum over moving points (true flow > 1 mm, valid depth)
    of |noisy target − true flow|² in cm² over their count, summed here pair by pair; the
    re-association moves some targets, but the arm's parts span many windows, so the
    targets keep most of the motion: their error is above 0 and below No-Motion's."""
    from learned_systems.flow.evaluation import flow_table

    data = FlowPairs(dataset, "all", association_noise="9x9")
    total = no_motion = count = 0.0
    for i in range(len(data)):
        item = data[i]
        moving = (item["true_flow"].norm(dim=0) > 1e-3) & (item["cloud"][2] > 0)
        total += ((item["flow"] - item["true_flow"]) * 100).pow(2).sum(0)[moving].sum().item()
        no_motion += (item["true_flow"] * 100).pow(2).sum(0)[moving].sum().item()
        count += moving.sum().item()
    result = flow_table({}, dataset, None, "all", association_noise="9x9")["targets_9x9"]
    assert result["moving_points"] == count > 0
    assert result["flow_mse_cm2"] == pytest.approx(total / count, rel=1e-5)
    assert 0 < result["flow_mse_cm2"] < 0.5 * no_motion / count


def test_box_sequences_push_boxes():
    config = DatasetConfig(scenario="boxes_multiple", frames_per_sequence=20, fps=20.0, k=3)
    s = make_generator(config).sequence(2)
    assert s["commands"].shape[1] == 10 and s["joint_positions"].shape[1] == 0

    def travelled(body: int) -> float:
        positions = np.array([np.linalg.inv(X[0]) @ X[body] for X in s["X_CB"]])[:, :3, 3]
        return float(np.linalg.norm(positions[-1] - positions[0]))

    assert travelled(1) > 0.05  # the ball rolled into the box
    assert travelled(2) > 0.005  # and knocked it on
    quaternions = s["commands"][:, 3:7]
    np.testing.assert_allclose(np.linalg.norm(quaternions, axis=1), 1.0, atol=1e-9)


@pytest.mark.slow
def test_generate_data_script_reports_throughput_and_motion(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parent.parent / "scripts" / "generate_data.py"
    command = [
        sys.executable,
        str(script),
        "--scenario",
        "boxes_single",
        "--frames",
        "20",
        "--sequence-frames",
        "10",
        "--out",
        str(tmp_path / "boxes"),
        "--quiet",
        "--stats-pairs",
        "5",
    ]
    result = subprocess.run(command, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert "frames/s" in result.stdout and "mean_moving_flow_cm" in result.stdout
    meta = json.loads((tmp_path / "boxes" / "meta.json").read_text())
    assert (meta["fps"], meta["k"]) == (20.0, 3)  # the thesis's 0.15 s between a pair's frames
    again = subprocess.run([*command, "--k", "2"], capture_output=True, text=True, timeout=300)
    assert again.returncode == 2 and "other settings" in again.stderr


def test_the_realistic_variant_renders_meshes_along_the_same_motions(baxter_generator):
    config = dc.replace(baxter_generator.config, visual_variant="realistic")
    meshes = make_generator(config)
    assert meshes.meta().generator["visual_variant"] == "realistic"
    a, b = baxter_generator.sequence(3), meshes.sequence(3)
    np.testing.assert_array_equal(a["joint_positions"], b["joint_positions"])
    np.testing.assert_array_equal(a["X_CB"], b["X_CB"])
    arm_a, arm_b = a["bodies"] >= 9, b["bodies"] >= 9  # the right arm's links
    assert arm_a.any() and arm_b.any() and not np.array_equal(arm_a, arm_b)
    assert data_visual_variant(meshes.meta().generator) == "realistic"
    assert data_visual_variant(None) == data_visual_variant({}) == "primitive"
    with pytest.raises(DatasetError, match="visual_variant must be one of"):
        baxter_config(visual_variant="photoreal").validate()
    with pytest.raises(DatasetError, match="applies to the baxter scenario"):
        DatasetConfig(scenario="boxes_single", visual_variant="realistic").validate()


def test_in_view_sequences_start_with_the_wrist_and_hand_whole_in_the_image(monkeypatch):
    in_view = make_generator(baxter_config(motion=ArmMotionConfig(joint_range=0.8, in_view=True)))
    anywhere = make_generator(baxter_config(motion=ArmMotionConfig(joint_range=0.8)))
    last = max(in_view.meta().body_labels)
    labels = np.array(in_view.meta().body_labels)

    def whole(bodies):
        links = labels[bodies]
        edges = np.concatenate([links[0], links[-1], links[:, 0], links[:, -1]])
        return not np.isin(edges, [last - 1, last]).any() and (links == last).sum() >= 192

    starts = [in_view.sequence(i)["bodies"][0] for i in range(6)]
    assert all(whole(b) for b in starts)
    assert not all(whole(anywhere.sequence(i)["bodies"][0]) for i in range(6))
    monkeypatch.setattr(in_view, "arm_in_view", lambda q: False)
    with pytest.raises(DatasetError, match="has the arm in view"):
        in_view.sequence(0)


def test_clutter_stands_between_the_camera_and_the_arm_labelled_background(baxter_generator):
    """The same motions as without clutter; the clutter's bodies are background (label 0)
    and static, and the depth changes only where they are seen; each shown object lies on
    the way from the arm to the camera (nearer the camera than the farthest arm body), the
    others parked below the floor."""
    config = dc.replace(baxter_generator.config, clutter=len(CLUTTER_OBJECTS))
    cluttered = make_generator(config)
    meta = cluttered.meta()
    clutter = [meta.body_names.index(f"clutter::{name}") for name in CLUTTER_OBJECTS]
    assert all(meta.body_labels[b] == 0 for b in clutter)
    seen = 0
    for index in range(4):
        a, b = baxter_generator.sequence(index), cluttered.sequence(index)
        np.testing.assert_array_equal(a["joint_positions"], b["joint_positions"])
        np.testing.assert_array_equal(
            b["X_CB"][:, clutter], b["X_CB"][:1, clutter].repeat(FRAMES, 0)
        )
        in_view = np.isin(b["bodies"], clutter)
        seen += in_view.any()
        # elsewhere the same depth, to the storage's 0.1 mm (the rasteriser rounds alike)
        outside = b["depth"][~in_view].astype(int) - a["depth"][~in_view]
        assert np.abs(outside).max() <= 1 and np.mean(outside != 0) < 1e-4
    assert seen >= 2
    rng = np.random.default_rng(0)
    q = baxter_generator.lower + 0.5 * (baxter_generator.upper - baxter_generator.lower)
    plant = cluttered.scene.plant
    context = plant.CreateDefaultContext()
    arm = np.flatnonzero(np.array(meta.body_labels) > 0)
    camera = cluttered.scene.camera_pose().translation()
    for _ in range(5):
        plant.SetPositions(context, cluttered.clutter_positions(rng, q))
        farthest = max(
            np.linalg.norm(
                plant.EvalBodyPoseInWorld(context, plant.get_body(BodyIndex(int(i)))).translation()
                - camera
            )
            for i in arm
        )
        for body in cluttered.clutter:
            p = plant.EvalBodyPoseInWorld(context, body).translation()
            assert p[2] < -10 or np.linalg.norm(p - camera) < farthest
    with pytest.raises(DatasetError, match="clutter must be in"):
        baxter_config(clutter=len(CLUTTER_OBJECTS) + 1).validate()
    with pytest.raises(DatasetError, match="clutter applies to the baxter"):
        DatasetConfig(scenario="boxes_single", clutter=1).validate()


def test_camera_placement_moves_each_sequence_s_camera_within_its_bounds(baxter_generator):
    """The same motions as with the fixed camera; within a sequence every body's pose in
    the camera frame differs from the fixed camera's by one rigid motion, the camera's
    (X_C'B = X_C'W X_WC X_CB), whose shift (world axes) and roll-pitch-yaw stay within the
    config's bounds, and which differs between sequences."""
    shift, turn = 0.1, 10.0
    config = dc.replace(baxter_generator.config, camera_shift=shift, camera_turn_deg=turn)
    placed = make_generator(config)
    X_WC = baxter_generator.scene.camera_pose()
    positions, first = [], None
    for index in range(3):
        a, b = baxter_generator.sequence(index), placed.sequence(index)
        np.testing.assert_array_equal(a["joint_positions"], b["joint_positions"])
        X_WCm = np.linalg.inv(b["X_CB"][0, 0])  # the world body's pose, inverted
        expected = np.linalg.inv(X_WCm) @ X_WC.GetAsMatrix4() @ a["X_CB"]
        np.testing.assert_allclose(b["X_CB"], expected, atol=1e-9)
        moved = X_WCm[:3, 3] - X_WC.translation()
        assert np.all(np.abs(moved) <= shift) and np.linalg.norm(moved) > 1e-3
        turned = RollPitchYaw(RotationMatrix(X_WCm[:3, :3] @ X_WC.rotation().matrix().T))
        assert np.all(np.abs(np.degrees(turned.vector())) <= turn + 1e-9)
        assert np.mean(np.abs(a["depth"].astype(int) - b["depth"]) > 100) > 0.01  # 1 cm
        positions.append(X_WCm[:3, 3])
        first = b if index == 0 else first
    assert np.linalg.norm(positions[0] - positions[1]) > 1e-3
    again = placed.sequence(0)  # each placement is drawn from the config's, not the last
    np.testing.assert_array_equal(again["X_CB"], first["X_CB"])
    with pytest.raises(DatasetError, match="camera_shift must be"):
        baxter_config(camera_shift=-0.1).validate()
    with pytest.raises(DatasetError, match="camera_fraction must be"):
        baxter_config(camera_fraction=1.5).validate()
    with pytest.raises(DatasetError, match="apply to the baxter"):
        DatasetConfig(scenario="boxes_single", camera_turn_deg=5.0).validate()


def test_camera_fraction_moves_that_share_of_sequences_with_the_same_placements(
    baxter_generator,
):
    """camera_fraction 0.5: about half of 40 sequences see from the config's camera, the
    others from the placement that camera_fraction 1 gives them (its own draws)."""
    config = dc.replace(
        baxter_generator.config, camera_shift=0.05, camera_turn_deg=5.0, camera_fraction=0.5
    )
    half = make_generator(config)
    nominal = half.scene.default_camera.GetAsMatrix4()
    moved = 0
    for index in range(40):
        X = half.sequence_camera(index).GetAsMatrix4()
        placement = half.camera_placement(sequence_rng(config.seed, index, stream=3))
        if np.array_equal(X, nominal):
            continue
        np.testing.assert_array_equal(X, placement.GetAsMatrix4())
        moved += 1
    assert 10 <= moved <= 30


class _TargetAsIs:
    """An IK stand-in: the whole-arm target is the sampled configuration itself."""

    def solve(self, q_now, q_sample, lower, upper):
        return q_sample


def test_joint_weights_pick_which_joint_a_single_joint_segment_moves():
    lower, upper = -np.ones(7), np.ones(7)
    moved = np.zeros(7)
    for seed in range(40):
        config = ArmMotionConfig(joint_weights=(0, 0, 0, 0, 1, 3, 0))
        motion = ArmMotion(config, np.random.default_rng(seed), lower, upper, _TargetAsIs(), 0.1)
        motion._new_segment(np.zeros(7))
        if motion._goal is None:  # a single-joint segment
            moved += motion._velocity != 0
    assert moved[[0, 1, 2, 3, 6]].sum() == 0
    assert moved[4] > 0 and moved[5] > moved[4]  # w1 weighs three times w0
    with pytest.raises(DatasetError, match="7 finite weights"):
        DatasetConfig(motion=ArmMotionConfig(joint_weights=(1, 1))).validate()
    with pytest.raises(DatasetError, match="thesis's motions"):
        DatasetConfig(motion=ArmMotionConfig(kind="babbling", joint_weights=(1,) * 7)).validate()


def test_the_pushed_ball_rolls_as_a_constant_force_makes_it():
    """Before it reaches the box the ball rolls without slipping under the constant force
    F, so its centre accelerates at a = F / (m (1 + 2/5)) (solid sphere): it is at
    ½ a t² from its start after t seconds."""
    from diagrams.data.boxes import BALL_MASS, BALL_RADIUS, BoxGenerator, sample_box_scene

    config = DatasetConfig(scenario="boxes_single", frames_per_sequence=12, fps=20.0, k=3)
    generator = BoxGenerator(config)
    params = sample_box_scene(sequence_rng(config.seed, 0), False, config.push_force)
    force = float(np.linalg.norm(params.force))
    assert config.push_force[0] <= force <= config.push_force[1]
    gap = np.linalg.norm(np.subtract(params.ball_xy, params.box_poses[0][:2])) - 0.075 - BALL_RADIUS
    ball = generator.meta().body_names.index("DefaultModelInstance::ball")
    arrays = generator.sequence(0)
    start = arrays["X_CB"][0, ball, :3, 3]
    acceleration = force / (BALL_MASS * 1.4)
    for t, X_CB in zip(arrays["times"], arrays["X_CB"], strict=True):
        expected = 0.5 * acceleration * t**2
        if expected > 0.8 * gap:  # the box may be in the way
            break
        travelled = np.linalg.norm(X_CB[ball, :3, 3] - start)
        assert travelled == pytest.approx(expected, rel=0.05, abs=2e-3)
    assert t > 0.2  # several frames were checked
