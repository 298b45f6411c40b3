"""Networks, losses and training: identity init, overfitting a tiny rigid-box batch,
bit-identical resume, and clear errors."""

import csv
import dataclasses as dc
import json
import shutil

import numpy as np
import pytest
import torch

from diagrams.data.common import DatasetConfig
from diagrams.data.format import read_meta
from diagrams.data.generation import generate_dataset
from learned_systems.common.checkpoints import (
    CheckpointError,
    export_flow_model,
    load_flow_model,
    save_flow_model,
)
from learned_systems.common.presets import preset
from learned_systems.common.run_folder import CsvLog, RunFolderError, read_csv
from learned_systems.common.se3 import blend_transforms, compose, se3_from_params, transform_points
from learned_systems.flow.datasets import FlowPairs
from learned_systems.flow.evaluation import (
    link_flow_ratios,
    mask_link_shares,
    moving_parts,
    pose_geometry,
)
from learned_systems.flow.losses import (
    link_relative_flow_loss,
    mask_label_loss,
    normalized_3d_loss,
    one_hot_masks,
    pair_balanced_3d_loss,
    pose_consistency_loss,
    training_loss,
)
from learned_systems.flow.networks import (
    ModelConfig,
    PoseTransition,
    WeightSharpener,
    for_inference,
    input_conv,
    make_model,
    max_pool_2x2,
)
from learned_systems.flow.training import PRESETS, PreloadedPairs, preload_pairs, train

SMALL = ModelConfig(
    num_masks=3, width=4, fc_width=32, control_dim=12, joint_dim=2, gamma_every=20, sigma_every=40
)


def rigid_boxes(batch: int = 8, seed: int = 0) -> dict:
    """Two boxes (left and right parts of a 16x16 image, 0.9-1.2 m away, in front of a
    wall) moved by known small rigid motions; the control is the two motions' parameters."""
    g = torch.Generator().manual_seed(seed)
    h = w = 16
    v, u = torch.meshgrid(torch.arange(h), torch.arange(w), indexing="ij")
    cloud = torch.zeros(batch, 3, h, w)
    masks = torch.zeros(batch, 3, h, w)
    for b in range(batch):
        left = int(torch.randint(4, 7, (1,), generator=g))
        right = int(torch.randint(10, 13, (1,), generator=g))
        z = torch.full((h, w), 1.5)
        z[:, :left] = 0.9 + 0.3 * torch.rand(1, generator=g)
        z[:, right:] = 0.9 + 0.3 * torch.rand(1, generator=g)
        cloud[b] = torch.stack([(u - 7.5) / 16 * z, (v - 7.5) / 16 * z, z])
        masks[b, 1, :, :left], masks[b, 2, :, right:] = 1, 1
    masks[:, 0] = 1 - masks[:, 1:].sum(1)
    params = torch.zeros(batch, 3, 6)
    params[:, 1:] = 0.05 * torch.randn(batch, 2, 6, generator=g)
    next_cloud = blend_transforms(cloud, masks, se3_from_params(params))
    return {
        "cloud": cloud,
        "next_cloud": next_cloud,
        "flow": next_cloud - cloud,
        "true_flow": next_cloud - cloud,
        "control": params[:, 1:].flatten(1),
        "joint_angles": torch.zeros(batch, 2),
        "next_joint_angles": torch.zeros(batch, 2),
        "masks": masks,
    }


@pytest.mark.parametrize(
    "name",
    ["se3posenet", "se3net", "se3net_large", "nopenalty", "flow", "flow_large", "se3net_ja"],
)
def test_initial_models_predict_zero_flow(name):
    model = make_model(name, SMALL).eval()
    out = model(rigid_boxes())
    assert out["flow"].shape == (8, 3, 16, 16)
    assert out["flow"].abs().max() < 1e-6
    if "masks" in out:
        torch.testing.assert_close(out["masks"].sum(1), torch.ones(8, 16, 16))


@pytest.mark.parametrize("small, large", [("se3net", "se3net_large"), ("flow", "flow_large")])
def test_large_models_are_the_small_ones_twice_as_wide(small, large):
    """The thesis's "Large" rows: every layer of the small network, twice its channels."""
    small_net, large_net = make_model(small, SMALL), make_model(large, SMALL)
    assert type(small_net) is type(large_net)
    assert large_net.config.width == 2 * SMALL.width
    assert large_net.config.fc_width == 2 * SMALL.fc_width
    assert len(list(small_net.parameters())) == len(list(large_net.parameters()))  # same layers
    assert large_net.encoder.channels == [2 * c for c in small_net.encoder.channels]


@pytest.mark.parametrize("shape", [(2, 3, 6, 8), (1, 4, 5, 7), (1, 1, 1, 1)])
def test_max_pool_without_gradients_is_max_pool2d(shape):
    x = torch.randn(*shape)
    expected = torch.nn.functional.max_pool2d(x, 2, ceil_mode=True)
    assert torch.equal(max_pool_2x2(x), expected)  # odd sizes: the last row/column alone
    tied = torch.zeros(1, 1, 2, 2, requires_grad=True)  # with autograd: max_pool2d, whose
    max_pool_2x2(tied).sum().backward()  # gradient goes to one of tied inputs (not 1/4 each)
    assert sorted(tied.grad.flatten().tolist()) == [0.0, 0.0, 0.0, 1.0]


@pytest.mark.parametrize("name", ["se3posenet", "se3posenet_ja"])
def test_pose_encoder_gives_poses_alone_and_their_features_decode_the_masks(name):
    encoder = make_model(name, SMALL).encoder.eval()
    torch.manual_seed(0)
    with torch.no_grad():
        for parameter in encoder.poses.out.parameters():  # move the poses off the identity
            parameter.normal_(0.0, 0.1)
        batch = rigid_boxes()
        joints = batch.get("joint_angles") if name.endswith("_ja") else None
        poses, masks = encoder(batch["cloud"], joints)
        alone, features = encoder.poses_alone(batch["cloud"], joints)
        torch.testing.assert_close(alone, poses)
        torch.testing.assert_close(encoder.masks_of(features, (16, 16)), masks)
    assert poses.shape == (8, 3, 3, 4) and masks.shape == (8, 3, 16, 16)


@pytest.mark.parametrize("name", ["se3posenet", "se3net"])
def test_masks_at_a_stride_are_the_input_size_in_blocks_and_train_every_decoder_stage(name):
    model = make_model(name, dc.replace(SMALL, mask_stride=2))
    decoder = model.decoder if name == "se3net" else model.encoder.decoder
    assert len(decoder.stages) == 4  # the full-resolution stage is left out
    batch = rigid_boxes()
    out = model(batch)
    masks = out["masks"]
    assert masks.shape == (8, 3, 16, 16)
    blocks = masks[..., ::2, ::2].repeat_interleave(2, -2).repeat_interleave(2, -1)
    torch.testing.assert_close(masks, blocks)  # each 2x2 block is one decoded pixel
    torch.testing.assert_close(masks.sum(1), torch.ones(8, 16, 16))
    training_loss(out, batch)["loss"].backward()
    assert all(p.grad is not None and p.grad.abs().sum() > 0 for p in decoder.parameters())
    for stride in (3, 32):
        with pytest.raises(ValueError, match="power of 2 below 32"):
            make_model(name, dc.replace(SMALL, mask_stride=stride))


def test_a_fold_runs_the_network_on_the_coarser_grid_and_must_divide_the_input():
    model = make_model("se3posenet", dc.replace(SMALL, input_fold=2, mask_stride=2))
    assert model.config.mask_grid_stride == 4
    batch = rigid_boxes()
    features = model.encoder.encoder(batch["cloud"])
    assert features[0].shape[-2:] == (4, 4)  # 16 / 2 folded, then pooled
    masks = model(batch)["masks"]
    assert masks.shape == (8, 3, 16, 16)
    blocks = masks[..., ::4, ::4].repeat_interleave(4, -2).repeat_interleave(4, -1)
    torch.testing.assert_close(masks, blocks)
    with pytest.raises(ValueError, match="does not fold by 3"):
        make_model("se3net", dc.replace(SMALL, input_fold=3))(batch)
    with pytest.raises(ValueError, match="input_fold must be 1"):
        make_model("flow", dc.replace(SMALL, input_fold=2))


def test_a_kinematic_chain_composes_each_links_pose_on_the_one_before():
    """With every relative transform a 0.1 rad turn about z and a 1 cm step in x, pose k
    (k >= 1) is k such turns composed; the background (pose 0) stands alone."""
    encoder = make_model("se3posenet", dc.replace(SMALL, num_masks=4, kinematic_chain=True)).encoder
    with torch.no_grad():
        encoder.poses.out.weight.zero_()
        encoder.poses.out.bias.copy_(torch.tensor([0.01, 0, 0, 0, 0, 0.1] * 4))
    poses, _ = encoder.eval()(rigid_boxes()["cloud"][:1])
    step = se3_from_params(torch.tensor([[[0.01, 0, 0, 0, 0, 0.1]]]), "axis_angle")[0, 0]
    expected = [step, step]
    for _ in range(2):
        expected.append(compose(expected[-1], step))
    torch.testing.assert_close(poses[0], torch.stack(expected), atol=1e-6, rtol=0)
    angle = torch.atan2(poses[0, :, 1, 0], poses[0, :, 0, 0])
    torch.testing.assert_close(angle, torch.tensor([0.1, 0.1, 0.2, 0.3]), atol=1e-6, rtol=0)


def test_mask_mean_centres_put_each_pose_on_its_masks_points():
    """At initialisation (the pose head's last layer is zero: no rotation, no offset) each
    pose's translation is its mask's weighted mean of the cloud's points, computed here
    by hand from the masks; a 3 cm offset in x moves every pose by 3 cm. The encoder
    alone (`poses_alone`) gives the same poses."""
    encoder = make_model("se3posenet", dc.replace(SMALL, mask_mean_centers=True)).encoder.eval()
    cloud = rigid_boxes()["cloud"][:2]
    poses, masks = encoder(cloud)
    weights = masks * (cloud[:, 2:3] > 0)
    by_hand = (weights[:, :, None] * cloud[:, None]).sum((-2, -1)) / weights.sum((-2, -1))[
        ..., None
    ]
    torch.testing.assert_close(poses[..., 3], by_hand, atol=1e-5, rtol=0)
    torch.testing.assert_close(poses[..., :3], torch.eye(3).expand(2, SMALL.num_masks, 3, 3))
    torch.testing.assert_close(encoder.poses_alone(cloud)[0], poses)
    with torch.no_grad():
        encoder.poses.out.bias.view(SMALL.num_masks, -1)[:, 0] = 0.03
    shifted, _ = encoder(cloud)
    torch.testing.assert_close(
        shifted[..., 3] - by_hand,
        torch.tensor([0.03, 0, 0]).expand(2, SMALL.num_masks, 3),
        atol=1e-5,
        rtol=0,
    )
    exact = make_model(
        "se3posenet", dc.replace(SMALL, mask_mean_centers=True, center_offsets=False)
    )
    exact.encoder.load_state_dict(encoder.state_dict())
    torch.testing.assert_close(exact.encoder.eval()(cloud)[0][..., 3], by_hand, atol=1e-5, rtol=0)
    with pytest.raises(ValueError, match="exclude each other"):
        make_model("se3posenet", dc.replace(SMALL, mask_mean_centers=True, kinematic_chain=True))


def test_the_shipped_pose_space_model_puts_its_poses_on_its_masks_points(tiny_data):
    from learned_systems.visuomotor.loop import SHIPPED_POSE_SPACE_CHECKPOINT

    model, checkpoint = load_flow_model(SHIPPED_POSE_SPACE_CHECKPOINT, "se3posenet")
    assert checkpoint["model_config"]["mask_mean_centers"]
    cloud = FlowPairs(tiny_data, "all", resolution=(120, 160))[0]["cloud"][None]
    with torch.no_grad():
        poses, masks = model.encoder(cloud)
    weights = masks * (cloud[:, 2:3] > 0)
    centroids = torch.einsum("bkhw,bihw->bki", weights, cloud) / weights.sum((-2, -1))[..., None]
    torch.testing.assert_close(poses[..., 3], centroids, atol=1e-4, rtol=0)


def test_a_resume_names_the_architecture_option_the_checkpoint_needs():
    from learned_systems.flow.training import check_architecture

    chained = dc.replace(SMALL, kinematic_chain=True)
    with pytest.raises(ValueError, match="resume it with --kinematic-chain$"):
        check_architecture("c.pt", dc.asdict(chained), SMALL)
    with pytest.raises(ValueError, match="resume it without --kinematic-chain$"):
        check_architecture("c.pt", dc.asdict(SMALL), chained)
    authors = dc.asdict(dc.replace(SMALL, kernel_sizes=(9, 7, 5, 3, 3)))
    with pytest.raises(ValueError, match="resume it with --kernel-sizes 9 7 5 3 3$"):
        check_architecture("c.pt", authors, SMALL)
    whole = dc.asdict(dc.replace(SMALL, pose_grid=(4, 5)))
    with pytest.raises(ValueError, match="resume it with --pose-grid 4 5$"):
        check_architecture("c.pt", whole, SMALL)
    check_architecture("c.pt", {}, SMALL)  # a checkpoint from before the fields: defaults


def test_a_pose_grid_of_the_bottlenecks_own_size_feeds_the_pose_head_the_whole_map():
    """At 64×96 the bottleneck is 2×3 (each of the 5 pools halves, rounding up): with
    pose_grid (2, 3) the head reads every cell of it, unpooled (each cell its own weight,
    where a mean would weigh them alike); the default (3, 4) repeats cells and reads 12
    per channel."""
    whole = make_model("se3posenet", dc.replace(SMALL, pose_grid=(2, 3))).encoder
    channels = whole.encoder.channels[-1]
    assert whole.poses.layers[0][0].in_features == 6 * channels
    default = make_model("se3posenet", SMALL).encoder
    assert default.poses.layers[0][0].in_features == 12 * channels
    cloud = torch.rand(2, 3, 64, 96) + torch.tensor([0.0, 0.0, 1.0])[:, None, None]
    features = whole.encoder(cloud)
    assert features[-1].shape[-2:] == (2, 3)
    torch.nn.init.normal_(whole.poses.out.weight)
    whole.eval()
    bottleneck = features[-1].detach().requires_grad_(True)
    params = whole._pose_head([*features[:-1], bottleneck], None)
    (grad,) = torch.autograd.grad(params.sum(), bottleneck)
    cells = grad[0, 0].flatten()
    assert (cells.abs() > 0).all() and cells.std() > 1e-3 * cells.abs().mean()
    poses, masks = whole(cloud)
    assert poses.shape == (2, 3, 3, 4) and masks.shape == (2, 3, 64, 96)


@pytest.mark.parametrize("name", ["se3posenet", "se3net", "flow"])
def test_the_authors_encoder_kernels_keep_every_stage_the_size_it_was(name):
    """Kernels 9, 7, 5, 3, 3 (the authors' pose encoder) pad to the same maps as 3s do,
    so the outputs keep their shapes; an even kernel is refused."""
    authors = make_model(name, dc.replace(SMALL, kernel_sizes=(9, 7, 5, 3, 3)))
    convs = [
        stage[0]
        for stage in (authors.encoder.encoder if name == "se3posenet" else authors.encoder).stages
    ]
    assert [c.kernel_size for c in convs] == [(9, 9), (7, 7), (5, 5), (3, 3), (3, 3)]
    batch = rigid_boxes()
    out, reference = authors(batch), make_model(name, SMALL)(batch)
    assert {k: v.shape for k, v in out.items()} == {k: v.shape for k, v in reference.items()}
    with pytest.raises(ValueError, match="must be odd"):
        make_model(name, dc.replace(SMALL, kernel_sizes=(4, 3, 3, 3, 3)))
    with pytest.raises(ValueError, match="give 5 kernel sizes"):
        make_model(name, dc.replace(SMALL, kernel_sizes=(3, 3)))


@pytest.mark.parametrize(
    "name, fold", [("se3posenet", 1), ("se3posenet", 2), ("se3net", 1), ("se3net", 2)]
)
def test_an_inference_copy_folds_batchnorm_and_computes_what_the_network_does(name, fold):
    torch.manual_seed(0)
    model = make_model(name, dc.replace(SMALL, input_fold=fold))
    with torch.no_grad():  # BatchNorm statistics and pose heads away from their defaults
        for module in model.modules():
            if isinstance(module, torch.nn.BatchNorm2d):
                module.running_mean.normal_(0.0, 0.5)
                module.running_var.uniform_(0.5, 2.0)
                module.weight.normal_(1.0, 0.2)
                module.bias.normal_(0.0, 0.2)
            if isinstance(module, torch.nn.Linear):
                module.weight.normal_(0.0, 0.1)
    model.train()
    copy = for_inference(model)
    assert model.training and any(isinstance(m, torch.nn.BatchNorm2d) for m in model.modules())
    assert not copy.training
    assert not any(isinstance(m, torch.nn.BatchNorm2d) for m in copy.modules())
    assert input_conv(copy).weight.is_contiguous(memory_format=torch.channels_last)
    batch = rigid_boxes()
    with torch.no_grad():
        expected, got = model.eval()(batch), copy(batch)
    for key in ("flow", "masks", "transforms"):
        torch.testing.assert_close(got[key], expected[key], atol=1e-5, rtol=1e-4)
    assert expected["flow"].abs().max() > 1e-3  # the networks move the boxes


@pytest.fixture
def one_torch_thread():
    """Runs a test on one torch thread: the tiny networks train faster on it (500 steps of
    the SE3-Pose-Net: 15 against 24 s with 2 threads on 2 cores)."""
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(previous)


def overfit_rigid_boxes(name: str, lr: float, seed: int, **config) -> tuple[float, float]:
    """Trains network `name` (width 8, γ +1 every 50 steps, `config` on top) for 500
    full-batch Adam steps on `rigid_boxes`, from `seed`. Returns (the mean flow error of
    the moving points over their mean motion: 1 at the start, the masks' purity: the
    lesser share of each box's pixels in the mask most of them are in, 0 where the two
    boxes are most in the same mask; NaN for a network without masks)."""
    torch.manual_seed(seed)
    batch = rigid_boxes()
    model = make_model(name, dc.replace(SMALL, width=8, fc_width=64, gamma_every=50, **config))
    optimizer = torch.optim.Adam(model.parameters(), lr=lr)
    schedule = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, 500)
    for _ in range(500):
        model.train()
        loss = training_loss(model(batch), batch)["loss"]
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        schedule.step()
        if hasattr(model, "sharpener"):
            model.sharpener.step()
    model.eval()
    with torch.no_grad():
        out = model(batch)
    motion = batch["flow"].norm(dim=1)
    moving = motion > 1e-3
    error = (out["flow"] - batch["flow"]).norm(dim=1)
    ratio = float(error[moving].mean() / motion[moving].mean())
    if "masks" not in out:
        return ratio, float("nan")
    winners = out["masks"].argmax(1)
    boxes = winners[:, :, :4], winners[:, :, 12:]  # pixels inside each box in every frame
    parts = [torch.mode(box.flatten()).values for box in boxes]
    if parts[0] == parts[1]:
        return ratio, 0.0
    return ratio, min(
        float((box == part).float().mean()) for box, part in zip(boxes, parts, strict=True)
    )


# 500 full-batch steps end chaotically: one seed's result changes with the CPU and the
# thread count (float rounding), so the SE3-Pose-Net is judged by the median of 3 seeds.
# Seeds 0-4 on one machine: the SE3-Net at 1e-3 ends at 9-12% of the motion
# and the flow model at 3e-3 at 15-17% (1 thread); the SE3-Pose-Net, with the local deltas
# that the Baxter models use, at 4e-3 at 17-31% with 1 and 2 threads (its flow goes through
# the encoded poses and the transition, held consistent by L_p; 1000 steps end there too),
# each box 88-100% in one mask. With camera-frame deltas it ended at 9-30% and its boxes
# 38-100% in one mask, which no bound on one seed or a median of 3 holds.
@pytest.mark.slow
@pytest.mark.parametrize(
    "name, lr, config, seeds, bound",
    [
        ("se3posenet", 4e-3, {"local_deltas": True}, 3, 0.35),
        ("se3net", 1e-3, {}, 1, 0.2),
        ("flow", 3e-3, {}, 1, 0.2),
    ],
)
def test_each_network_overfits_rigid_boxes_and_masks_separate_them(
    name, lr, config, seeds, bound, one_torch_thread
):
    results = np.array([overfit_rigid_boxes(name, lr, seed, **config) for seed in range(seeds)])
    ratio, purity = np.median(results, axis=0)
    assert ratio < bound  # from 1 at the start
    if not np.isnan(purity):  # each box (mostly) one part, the two boxes different parts
        assert purity > 0.7


def test_one_hot_masks_and_mask_label_loss_by_hand():
    labels = torch.zeros(1, 4, 4, dtype=torch.long)
    labels[0, 0, 0] = 2  # one pixel of link 2, fifteen of the background
    valid = torch.ones(1, 4, 4, dtype=torch.bool)
    exact = one_hot_masks(labels, 3)
    assert exact.shape == (1, 3, 4, 4) and (exact.sum(1) == 1).all()
    assert exact[0, 2, 0, 0] == 1 and exact[0, 0].sum() == 15 and exact[0, 1].sum() == 0
    assert mask_label_loss(exact, labels, valid) < 1e-6
    uniform = torch.full((1, 3, 4, 4), 1 / 3)
    assert mask_label_loss(uniform, labels, valid).item() == pytest.approx(np.log(3.0))
    # Each label weighs the same: the one wrong pixel of link 2 (m = 1/2 on it) costs
    # log 2 / 2 (the mean over the two labels present), not log 2 / 16.
    half = exact.clone()
    half[0, :, 0, 0] = torch.tensor([0.5, 0.0, 0.5])
    assert mask_label_loss(half, labels, valid).item() == pytest.approx(np.log(2) / 2)
    valid[0, 0, 0] = False  # pixels without depth do not count
    assert mask_label_loss(half, labels, valid) < 1e-6
    with pytest.raises(ValueError, match="label 2 has no mask"):
        mask_label_loss(exact[:, :2], labels, valid)
    with pytest.raises(ValueError, match="label 2 has no mask"):
        one_hot_masks(labels, 2)


@pytest.mark.slow
def test_mask_supervision_makes_the_masks_the_labels():
    """Rigid boxes whose two boxes move alike: the flow cannot tell them apart, the labels
    can (box 1 -> mask 1, box 2 -> mask 2)."""
    torch.manual_seed(0)
    batch = rigid_boxes()
    batch["labels"] = batch["masks"].argmax(1)
    model = make_model("se3posenet", dc.replace(SMALL, width=8, fc_width=64))
    optimizer = torch.optim.Adam(model.parameters(), lr=3e-3)
    valid = batch["cloud"][:, 2] > 0
    for _ in range(150):
        model.train()
        terms = training_loss(model(batch), batch, mask_weight=1.0)
        optimizer.zero_grad()
        terms["loss"].backward()
        optimizer.step()
    model.eval()
    with torch.no_grad():
        out = model(batch)
    assert (out["masks"].argmax(1) == batch["labels"]).float().mean() > 0.98
    assert mask_label_loss(out["masks"], batch["labels"], valid) < 0.1
    assert "mask_loss" not in training_loss(out, batch)  # off by default


def test_normalized_loss_by_hand():
    flow = torch.zeros(1, 3, 1, 2)
    target = torch.zeros(1, 3, 1, 2)
    target[0, 0, 0, 0] = 0.1  # one moving point of 10 cm
    flow[0, 0, 0, 1] = 0.01  # a static point predicted to move 1 cm
    valid = torch.ones(1, 1, 2, dtype=torch.bool)
    # (0.1² / (0.5·0.1 + 1e-3) + 0.01² / 1e-3) / 1 moving point
    expected = 0.01 / 0.051 + 1e-4 / 1e-3
    assert normalized_3d_loss(flow, target, valid).item() == pytest.approx(expected)


def test_pair_balanced_loss_by_hand():
    flow, target = torch.zeros(3, 3, 10, 10), torch.zeros(3, 3, 10, 10)
    target[0, 0, 0, :4] = 0.01  # pair 0: 4 points move 1 cm, predicted still
    target[1, 0, 1:6] = 0.02  # pair 1: 50 points move 2 cm, predicted exactly
    flow[1, 0, 1:6] = 0.02
    flow[2, 0, 9, 9] = 0.01  # pair 2: nothing moves, one point predicted to move 1 cm
    valid = torch.ones(3, 10, 10, dtype=torch.bool)
    small = 4 * 1e-4 / (0.5 * 0.01 + 1e-3)  # pair 0's sum of normalized errors
    spurious = 1e-4 / 1e-3
    # each pair over its own moving points, a still one over 1% of its 100 pixels
    expected = (small / 4 + 0 + spurious / 1) / 3
    assert pair_balanced_3d_loss(flow, target, valid).item() == pytest.approx(expected)
    # the thesis's loss divides both by the batch's 54 moving points
    thesis = normalized_3d_loss(flow, target, valid).item()
    assert thesis == pytest.approx((small + spurious) / 54)


def test_link_relative_loss_weighs_every_moving_link_of_every_pair_alike():
    flow, target = torch.zeros(2, 3, 10, 10), torch.zeros(2, 3, 10, 10)
    labels = torch.zeros(2, 10, 10, dtype=torch.long)
    labels[:, :5] = 1  # the shoulder: 50 points
    labels[:, 9, :2] = 7  # the hand: 2 points
    target[0, 0, :5] = 0.03  # pair 0: the shoulder moves 3 cm, predicted exactly
    flow[0, 0, :5] = 0.03
    target[0, 1, 9, :2] = 0.002  # and the hand 2 mm, predicted still
    target[1, 2, 9, :2] = 0.004  # pair 1: the hand alone moves 4 mm, predicted at half
    flow[1, 2, 9, :2] = 0.002
    flow[1, 0, 0, 0] = 0.05  # a still shoulder point predicted to move: not a moving point
    valid = torch.ones(2, 10, 10, dtype=torch.bool)
    # groups (pair 0, shoulder) 0, (pair 0, hand) 1, (pair 1, hand) (0.002 / 0.004)² = 0.25
    assert link_relative_flow_loss(flow, target, valid, labels).item() == pytest.approx(
        (0 + 1 + 0.25) / 3
    )
    assert link_relative_flow_loss(target, target, valid, labels).item() == 0.0
    still = torch.zeros_like(target)
    assert link_relative_flow_loss(still, target, valid, labels).item() == pytest.approx(1.0)
    nothing = link_relative_flow_loss(still, still, valid, labels)
    assert nothing.item() == 0.0


def test_the_centred_link_loss_sees_a_turn_and_not_a_translation():
    """A 4-point link turning about its centroid (true flow ±2 mm, opposite at opposite
    points, plus a common 1 cm translation): a prediction of the translation alone is
    perfect for none of the flow but the centred loss calls it as bad as no motion (1),
    and a prediction off by a common offset only costs nothing centred."""
    labels = torch.zeros(1, 2, 2, dtype=torch.long) + 3
    turn = torch.tensor([[0.002, -0.002], [-0.002, 0.002]])
    target = torch.zeros(1, 3, 2, 2)
    target[0, 0] = 0.01  # the translation
    target[0, 1] = turn
    translation = target.clone()
    translation[0, 1] = 0.0
    shifted = target.clone()
    shifted[0, 2] = 0.005
    valid = torch.ones(1, 2, 2, dtype=torch.bool)
    loss = link_relative_flow_loss
    assert loss(translation, target, valid, labels, centred=True).item() == pytest.approx(1.0)
    assert loss(translation, target, valid, labels).item() < 0.04  # 8e-6 / 4.16e-4 per point
    assert loss(shifted, target, valid, labels, centred=True).item() == pytest.approx(0.0)
    assert loss(target, target, valid, labels, centred=True).item() == 0.0


@pytest.mark.parametrize("into_deltas", [False, True])
def test_pose_consistency_by_hand_and_where_its_gradient_goes(into_deltas):
    """p_t = identity, Δp a 1 cm step in x, h_enc(x_{t+1}) a 3 cm step: the error is 2 cm
    on one entry (0.02² summed, over 1 part); the gradient always reaches both poses and
    reaches Δp only with `into_deltas`."""
    poses = torch.eye(3, 4)[None, None].clone().requires_grad_()
    deltas = torch.eye(3, 4)[None, None].clone()
    deltas[..., 0, 3] = 0.01
    deltas.requires_grad_()
    encoded_next = torch.eye(3, 4)[None, None].clone()
    encoded_next[..., 0, 3] = 0.03
    encoded_next.requires_grad_()
    loss = pose_consistency_loss(poses, deltas, encoded_next, into_deltas)
    assert loss.item() == pytest.approx(0.02**2)
    loss.backward()
    assert poses.grad.abs().sum() > 0 and encoded_next.grad.abs().sum() > 0
    assert (deltas.grad is not None and deltas.grad.abs().sum() > 0) == into_deltas


def test_relative_consistency_divides_each_parts_error_by_its_own_motion():
    """Part 0 still (Δp = I) and 1 cm off; part 1 stepped 10 cm and 1 cm off: plain, both
    weigh 1e-4; relative, part 0 over the floor and part 1 over its 0.1² motion."""
    from learned_systems.flow.losses import RELATIVE_CONSISTENCY_FLOOR

    poses = torch.eye(3, 4).repeat(1, 2, 1, 1)
    deltas = poses.clone()
    deltas[0, 1, 0, 3] = 0.1
    encoded_next = deltas.clone()
    encoded_next[0, :, 1, 3] += 0.01
    plain = pose_consistency_loss(poses, deltas, encoded_next)
    assert plain.item() == pytest.approx(1e-4)
    relative = pose_consistency_loss(poses, deltas, encoded_next, relative=True)
    expected = (1e-4 / RELATIVE_CONSISTENCY_FLOOR + 1e-4 / 0.1**2) / 2
    assert relative.item() == pytest.approx(expected)


def test_residual_fit_loss_weights_what_the_reference_misses():
    """Two moving points, a (cart) moving 1 cm in x and b (pole) moving 1 cm in y, and a
    static one: the reference moves like a, so the weights fall on b alone; a candidate
    moving like b scores 0, one moving like a scores b's error under a's motion by hand."""
    from learned_systems.flow.losses import residual_fit_loss

    points = torch.tensor([[[0.0, 1.0, 2.0], [0.0, 0.0, 0.0], [1.0, 1.0, 1.0]]])
    target = torch.tensor([[[0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.0]]])
    moving = torch.tensor([[True, True, False]])

    def shift(x, y):
        T = torch.eye(3, 4)[None].clone()
        T[0, :2, 3] = torch.tensor([x, y])
        return T

    like_a = shift(0.01, 0.0).requires_grad_(True)
    like_b = shift(0.0, 0.01).requires_grad_(True)
    assert residual_fit_loss(points, target, moving, like_a, like_b).item() == pytest.approx(0)
    wrong = residual_fit_loss(points, target, moving, like_a, like_a)
    expected = (0.01**2 + 0.01**2) / (0.5 * 0.01 + 1e-3)  # b's error under a's motion
    assert wrong.item() == pytest.approx(expected, rel=1e-5)
    wrong.backward()
    assert like_a.grad is not None and like_a.grad.abs().sum() > 0  # as the candidate only
    reference = shift(0.01, 0.0).requires_grad_(True)
    residual_fit_loss(points, target, moving, reference, like_b + 0.001).backward()
    assert reference.grad is None or reference.grad.abs().sum() == 0


def test_sharpening_schedule_and_its_state():
    sharpener = WeightSharpener(ModelConfig(gamma_every=10, sigma_every=20))
    assert (sharpener.gamma, sharpener.sigma) == (1.0, 0.0)
    for _ in range(45):
        sharpener.step()
    assert sharpener.gamma == 5.0 and sharpener.sigma == pytest.approx(0.02)
    restored = WeightSharpener(ModelConfig(gamma_every=10, sigma_every=20))
    restored.load_state_dict(sharpener.state_dict())
    assert restored.gamma == 5.0
    masks = torch.softmax(torch.randn(2, 4, 3, 3), dim=1)
    sharper = restored.eval()(masks)
    torch.testing.assert_close(sharper.sum(1), torch.ones(2, 3, 3))
    assert (sharper.max(1).values >= masks.max(1).values - 1e-6).all()
    logits = 5 * torch.randn(2, 4, 3, 3)  # out of training masks() is softmax(γ z) ...
    torch.testing.assert_close(restored.eval().masks(logits), restored(logits.softmax(1)))
    restored.train()  # ... and in training forward's noisy sharpening
    torch.manual_seed(1)
    noisy = restored.masks(logits)
    torch.manual_seed(1)
    torch.testing.assert_close(noisy, restored(logits.softmax(1)))


@pytest.mark.parametrize("local", [False, True])
def test_local_deltas_turn_each_pose_about_its_own_origin(local):
    """A transition whose head always says "turn 0.3 rad about z": in the camera frame
    (thesis) that is the delta itself; in each pose's frame it becomes p D p⁻¹, which
    keeps the pose's origin in place and turns about the pose's own z axis."""
    torch.manual_seed(0)
    transition = PoseTransition(ModelConfig(num_masks=2, fc_width=8, local_deltas=local))
    transition = transition.double()
    turn = torch.tensor([0.0, 0.0, 0.0, 0.0, 0.0, 0.3], dtype=torch.double)
    with torch.no_grad():
        transition.delta.out.bias.copy_(turn.repeat(2))
    poses = se3_from_params(torch.randn(3, 2, 6, dtype=torch.double))
    delta = transition(poses, torch.randn(3, 7, dtype=torch.double))
    D = se3_from_params(turn.expand(3, 2, 6))
    if not local:
        torch.testing.assert_close(delta, D)
        return
    torch.testing.assert_close(compose(delta, poses), compose(poses, D))
    origins = poses[..., 3:]
    torch.testing.assert_close(transform_points(delta, origins), origins)
    z_axes = poses[..., :3, 2:3]
    torch.testing.assert_close(delta[..., :3] @ z_axes, z_axes)
    angle = torch.arccos((delta[..., :3].diagonal(dim1=-2, dim2=-1).sum(-1) - 1) / 2)
    torch.testing.assert_close(angle, torch.full((3, 2), 0.3, dtype=torch.double))


def test_wrong_shapes_and_nan_inputs_are_clear_errors():
    model = make_model("se3net", SMALL).eval()
    batch = rigid_boxes()
    with pytest.raises(ValueError, match=r"cloud must be \(B, 3, H, W\)"):
        model({**batch, "cloud": batch["cloud"][:, :2]})
    bad = batch["cloud"].clone()
    bad[0, 2, 0, 0] = float("nan")
    with pytest.raises(ValueError, match="NaN"):
        model({**batch, "cloud": bad})
    with pytest.raises(ValueError, match="unknown model"):
        make_model("se3posenett", SMALL)


@pytest.fixture(scope="module")
def tiny_data(tmp_path_factory):
    out = tmp_path_factory.mktemp("tiny")
    generate_dataset(DatasetConfig(frames_per_sequence=12), out, 48, progress=False)
    return out


def tiny_config(**changes):
    base = preset(
        PRESETS,
        "cpu",
        width=4,
        fc_width=32,
        batch_size=4,
        iterations=12,
        log_every=4,
        eval_every=6,
        checkpoint_every=6,
        val_pairs=8,
        loader_workers=0,
    )
    return dc.replace(base, **changes)


def test_a_csv_log_resumed_under_new_columns_keeps_every_value_under_its_header(tmp_path):
    path = tmp_path / "metrics.csv"
    # an older version's file: no learning_rate column, and a row that a version logging
    # it appended without rewriting the header
    path.write_text("iteration,loss,gamma\n4,0.5,1\n8,0.4,2,0.001\n")
    log = CsvLog(path, ["iteration", "loss", "learning_rate"])
    log.write({"iteration": 12, "loss": 0.3, "learning_rate": 0.0005, "ignored": 1})
    log.close()
    assert list(csv.reader(path.read_text().splitlines())) == [
        ["iteration", "loss", "learning_rate", "gamma"],
        ["4", "0.5", "", "1"],
        ["8", "0.4", "0.001", "2"],
        ["12", "0.3", "0.0005", ""],
    ]
    CsvLog(path, ["iteration", "loss"], restart=True).close()  # a run started afresh
    assert list(csv.reader(path.read_text().splitlines())) == [["iteration", "loss"]]
    log = CsvLog(path, ["iteration", "loss"])  # resumed with the same columns: appended
    log.write({"iteration": 4, "loss": 0.2})
    log.close()
    assert list(csv.reader(path.read_text().splitlines())) == [["iteration", "loss"], ["4", "0.2"]]
    log = CsvLog(path, ["iteration", "loss"])
    log.write({"iteration": 8, "loss": 0.1})  # logged, then the run crashed before a checkpoint
    log.close()
    log = CsvLog(path, ["iteration", "loss"], keep=lambda row: int(row["iteration"]) <= 4)
    log.write({"iteration": 8, "loss": 0.15})  # resumed from the checkpoint at 4
    log.close()
    assert path.read_text().splitlines() == ["iteration,loss", "4,0.2", "8,0.15"]


@pytest.mark.slow
def test_resuming_with_a_restretched_schedule_warns(tiny_data, tmp_path):
    first = tiny_config(schedule_iterations=6000)  # γ +1 every iteration: 13 at 12
    train(first, tiny_data, tmp_path, progress=False)
    longer = dc.replace(first, iterations=24)  # γ +1 every 2 iterations: 7 at 12
    with pytest.warns(UserWarning, match="γ goes from 13 to 7"):
        train(longer, tiny_data, tmp_path, resume=True, progress=False)


@pytest.mark.slow
def test_resume_continues_bit_identically(tiny_data, tmp_path, monkeypatch):
    import learned_systems.flow.training as training

    straight = tmp_path / "straight"
    train(tiny_config(), tiny_data, straight, progress=False)
    interrupted = tmp_path / "interrupted"
    original = training.BatchStream.indices

    def killed_at_seven(self, iteration):
        if iteration == 7:
            raise KeyboardInterrupt  # after the checkpoint of iteration 6
        return original(self, iteration)

    monkeypatch.setattr(training.BatchStream, "indices", killed_at_seven)
    with pytest.raises(KeyboardInterrupt):
        train(tiny_config(), tiny_data, interrupted, progress=False)
    monkeypatch.setattr(training.BatchStream, "indices", original)
    (interrupted / "val.csv").unlink()  # lost: the resumed run starts a new one
    train(tiny_config(), tiny_data, interrupted, resume=True, progress=False)
    val_rows = (interrupted / "val.csv").read_text().splitlines()
    assert val_rows[0].startswith("iteration,") and val_rows[-1].startswith("12,")
    a = torch.load(straight / "checkpoints" / "last.pt", weights_only=False)["model_state"]
    b = torch.load(interrupted / "checkpoints" / "last.pt", weights_only=False)["model_state"]
    assert a.keys() == b.keys()
    for key in a:
        assert torch.equal(a[key], b[key]), key
    rows = (interrupted / "metrics.csv").read_text().splitlines()
    assert [r.split(",")[0] for r in rows[1:]] == ["4", "8", "12"]
    assert (straight / "loss.png").exists() and (straight / "config.json").exists()
    generator = read_meta(tiny_data).generator  # what the model saw, kept for its users
    assert (
        torch.load(straight / "checkpoints" / "last.pt", weights_only=False)["data_generator"]
        == generator
    )
    exported = export_flow_model(straight / "checkpoints" / "last.pt", tmp_path / "small.pt")
    assert torch.load(exported, weights_only=False)["data_generator"] == generator
    # a fine-tune: a run folder holding the exported checkpoint, resumed for 6 more steps
    tuned = tmp_path / "tuned"
    (tuned / "checkpoints").mkdir(parents=True)
    shutil.copy(exported, tuned / "checkpoints" / "last.pt")
    longer = tiny_config(
        iterations=18, schedule_iterations=tiny_config().schedule_iterations * 3 // 2
    )
    with pytest.warns(UserWarning, match="no optimizer state.*Adam starts afresh"):
        train(longer, tiny_data, tuned, resume=True, progress=False)
    after = torch.load(tuned / "checkpoints" / "last.pt", weights_only=False)
    assert after["iteration"] == 18 and after["optimizer_state"] is not None
    assert any(not torch.equal(after["model_state"][key], a[key]) for key in a)
    rows = (tuned / "metrics.csv").read_text().splitlines()
    assert rows[0].startswith("iteration,") and [r.split(",")[0] for r in rows[1:]] == ["16", "18"]
    with pytest.raises(RunFolderError, match="resume"):
        train(tiny_config(), tiny_data, straight, progress=False)


@pytest.mark.slow
def test_best_checkpoint_holds_the_lowest_validation_error_across_a_resume(
    tiny_data, tmp_path, monkeypatch
):
    import learned_systems.flow.training as training

    evaluate = training.evaluate_pairs
    errors = iter([3.0, 1.0, 2.0, 0.5])  # scripted validation errors, cm²

    def scripted(model, pairs, batch_size=32):
        return {**evaluate(model, pairs, batch_size), "flow_mse_cm2": next(errors)}

    monkeypatch.setattr(training, "evaluate_pairs", scripted)
    config = tiny_config(eval_every=4)  # evaluated at 4, 8 and 12, then the final metrics
    first = train(config, tiny_data, tmp_path, progress=False)
    best = torch.load(tmp_path / "checkpoints" / "best.pt", weights_only=False)
    # the final metrics' 0.5 is no checkpoint's evaluation
    assert best["iteration"] == 8 and first["best_flow_mse_cm2"] == 1.0
    # resumed: 18 and 24 are worse than the best so far (read back from val.csv), so best.pt
    # stays at 8
    errors = iter([5.0, 4.0, 0.5])
    longer = dc.replace(config, iterations=24, eval_every=6)
    second = train(longer, tiny_data, tmp_path, resume=True, progress=False)
    best = torch.load(tmp_path / "checkpoints" / "best.pt", weights_only=False)
    assert best["iteration"] == 8 and second["best_flow_mse_cm2"] == 1.0
    assert torch.load(tmp_path / "checkpoints" / "last.pt", weights_only=False)["iteration"] == 24


@pytest.mark.slow
@pytest.mark.parametrize("name", ["se3posenet", "se3net"])
def test_a_folded_export_computes_on_the_full_cloud_what_its_source_did_subsampled(
    name, tiny_data, tmp_path
):
    """`export_flow_model(input_fold=2)` of a 60x80 model: at 120x160 its first conv reads
    the pixel of each 2x2 block that subsampling keeps, so its outputs are the source's on
    the subsampled cloud (masks in 2x2 blocks); a fine-tune at 120x160 then trains the
    weights of the other pixels, which start at zero."""
    run = tmp_path / "run"
    train(tiny_config(model=name, iterations=2), tiny_data, run, progress=False)
    source, _ = load_flow_model(run / "checkpoints" / "last.pt")
    tuned = tmp_path / "tuned" / "checkpoints" / "last.pt"
    folded, checkpoint = load_flow_model(
        export_flow_model(run / "checkpoints" / "last.pt", tuned, input_fold=2)
    )
    assert tuple(checkpoint["train_config"]["resolution"]) == (120, 160)
    assert checkpoint["model_config"]["input_fold"] == 2
    pairs = FlowPairs(tiny_data, "val", resolution=(120, 160))
    keys = ("cloud", "control", "flow", "labels")
    batch = {k: torch.stack([pairs[i][k] for i in range(3)]) for k in keys}
    subsampled = {k: v[..., ::2, ::2] if v.ndim > 2 else v for k, v in batch.items()}
    with torch.no_grad():
        full = folded(batch)
        small = source(subsampled)
        # trained on its masks' grid, it starts where its source's training left off
        torch.testing.assert_close(
            training_loss(full, batch, mask_weight=0.1, grid_stride=2),
            training_loss(small, subsampled, mask_weight=0.1),
        )
    assert full["masks"].shape == (3, 8, 120, 160)
    torch.testing.assert_close(full["masks"][..., ::2, ::2], small["masks"], atol=1e-5, rtol=0)
    torch.testing.assert_close(full["transforms"], small["transforms"], atol=1e-5, rtol=0)
    torch.testing.assert_close(full["flow"][..., ::2, ::2], small["flow"], atol=1e-5, rtol=0)
    with pytest.raises(ValueError, match="folded already"):
        export_flow_model(tuned, tmp_path / "twice.pt", input_fold=2)
    with pytest.raises(ValueError, match="resume it with --input-fold 2"):
        train(tiny_config(model=name, iterations=4, resolution=(120, 160)), tiny_data,
              tuned.parent.parent, resume=True, progress=False)  # fmt: skip
    with pytest.warns(UserWarning, match="no optimizer state"):
        train(
            tiny_config(model=name, iterations=4, resolution=(120, 160), input_fold=2),
            tiny_data,
            tuned.parent.parent,
            resume=True,
            progress=False,
        )
    first = [k for k in checkpoint["model_state"] if k.endswith("stages.0.0.weight")][0]
    before = checkpoint["model_state"][first]
    after = torch.load(tuned, weights_only=False)["model_state"][first]
    others = [c for c in range(before.shape[1]) if c % 4]  # the pixels subsampling drops
    assert not before[:, others].any() and after[:, others].abs().sum() > 0


@pytest.mark.slow
@pytest.mark.parametrize("name", ["se3posenet", "se3net"])
def test_a_fine_tune_of_the_input_conv_changes_that_conv_alone(name, tiny_data, tmp_path):
    # a folded export's first conv learns its new pixels; every other weight and every
    # BatchNorm statistic stays as it was
    run = tmp_path / "run"
    train(tiny_config(model=name, iterations=2), tiny_data, run, progress=False)
    tuned = tmp_path / "tuned" / "checkpoints" / "last.pt"
    folded, before = load_flow_model(
        export_flow_model(run / "checkpoints" / "last.pt", tuned, input_fold=2)
    )
    conv = input_conv(folded)
    assert isinstance(conv, torch.nn.Conv2d) and conv.in_channels == 3 * 2 * 2
    with pytest.warns(UserWarning, match="no optimizer state"):
        train(
            tiny_config(model=name, iterations=4, resolution=(120, 160), input_fold=2,
                        trained="input_conv"),
            tiny_data, tuned.parent.parent, resume=True, progress=False,
        )  # fmt: skip
    after = torch.load(tuned, weights_only=False)["model_state"]
    changed = {k for k, v in before["model_state"].items() if not torch.equal(after[k], v)}
    prefix = "encoder.encoder." if name == "se3posenet" else "encoder."
    schedule = {k for k in changed if k.endswith("sharpener.iteration")}
    assert changed - schedule == {prefix + "stages.0.0.weight", prefix + "stages.0.0.bias"}
    with pytest.raises(ValueError, match="needs a model with masks"):
        train(tiny_config(model="flow", trained="input_conv"), tiny_data, tmp_path / "bad")


@pytest.mark.slow
def test_a_checkpoint_exported_at_a_mask_stride_keeps_its_weights_and_tunes_its_masks(
    tiny_data, tmp_path
):
    run = tmp_path / "run"
    train(tiny_config(model="se3posenet", iterations=2), tiny_data, run, progress=False)
    source = torch.load(run / "checkpoints" / "last.pt", weights_only=False)["model_state"]
    tuned = tmp_path / "tuned" / "checkpoints" / "last.pt"
    export_flow_model(run / "checkpoints" / "last.pt", tuned, mask_stride=2)
    model, checkpoint = load_flow_model(tuned)
    assert checkpoint["model_config"]["mask_stride"] == 2
    assert checkpoint["train_config"]["mask_stride"] == 2
    derived = model.state_dict()
    # width 4: the decoder's fourth stage has the 4 channels the 1x1 head reads, as the last
    dropped = {k for k in source if k.startswith("encoder.decoder.stages.4.")}
    assert dropped and source.keys() - derived.keys() == dropped
    assert derived.keys() <= source.keys()
    for key in derived:
        assert torch.equal(derived[key], source[key]), key
    # the fine-tune of the masks alone: the poses, the transition and their BatchNorm
    # statistics stay as they were
    with pytest.warns(UserWarning, match="no optimizer state"):
        train(
            tiny_config(model="se3posenet", iterations=4, mask_stride=2, trained="mask_decoder"),
            tiny_data,
            tuned.parent.parent,
            resume=True,
            progress=False,
        )
    after = torch.load(tuned, weights_only=False)
    assert after["iteration"] == 4
    changed = {k for k in derived if not torch.equal(after["model_state"][k], derived[k])}
    schedule = {k for k in changed if k.endswith("sharpener.iteration")}  # one buffer, 2 names
    assert schedule and changed - schedule
    assert all(k.startswith("encoder.decoder.") for k in changed - schedule)
    with pytest.raises(ValueError, match="resume it with trained='mask_decoder'"):
        train(tiny_config(model="se3posenet", iterations=6, mask_stride=2), tiny_data,
              tuned.parent.parent, resume=True, progress=False)  # fmt: skip
    with pytest.raises(ValueError, match="trained must be one of"):
        train(tiny_config(trained="decoder"), tiny_data, tmp_path / "bad", progress=False)
    with pytest.raises(ValueError, match="needs a model with masks"):
        train(tiny_config(model="flow", trained="mask_decoder"), tiny_data, tmp_path / "bad")


def test_the_learning_rate_anneals_linearly_over_the_last_iterations():
    from learned_systems.flow.training import ANNEAL_FLOOR, learning_rate_at

    config = tiny_config(learning_rate=1e-3, iterations=100, anneal_iterations=40)
    # constant for the first 60 steps, then 1e-3 · (0.01 + 0.99 · remaining / 40)
    assert learning_rate_at(config, 0) == learning_rate_at(config, 60) == 1e-3
    assert learning_rate_at(config, 80) == pytest.approx(1e-3 * (0.01 + 0.99 * 0.5))
    assert learning_rate_at(config, 99) == pytest.approx(1e-3 * (0.01 + 0.99 / 40))
    assert learning_rate_at(config, 100) == pytest.approx(1e-3 * ANNEAL_FLOOR)
    assert learning_rate_at(dc.replace(config, anneal_iterations=0), 99) == 1e-3


@pytest.mark.slow
def test_a_resumed_run_follows_its_configs_learning_rate(tiny_data, tmp_path):
    """The saved optimizer state carries the old lr; the resumed run uses its config's
    and logs it, annealed over the last iterations."""
    train(tiny_config(learning_rate=1e-3), tiny_data, tmp_path, progress=False)  # to 12
    longer = tiny_config(learning_rate=5e-4, iterations=24, anneal_iterations=8)
    train(longer, tiny_data, tmp_path, resume=True, progress=False)
    rows = read_csv(tmp_path / "metrics.csv")
    rates = {int(r["iteration"]): float(r["learning_rate"]) for r in rows if r["learning_rate"]}
    # logged after step i + 1 = 16, 20, 24: the lr of step i (remaining 9, 5, 1 of 8 → const)
    assert rates[16] == pytest.approx(5e-4)
    assert rates[20] == pytest.approx(5e-4 * (0.01 + 0.99 * 5 / 8))
    assert rates[24] == pytest.approx(5e-4 * (0.01 + 0.99 / 8))
    saved = torch.load(tmp_path / "checkpoints" / "last.pt", weights_only=False)
    assert saved["optimizer_state"]["param_groups"][0]["lr"] == pytest.approx(rates[24])
    with pytest.raises(ValueError, match="anneal_iterations must be between"):
        train(tiny_config(anneal_iterations=13), tiny_data, tmp_path / "bad")


def test_training_with_mask_supervision_logs_its_loss(tiny_data, tmp_path):
    train(
        tiny_config(mask_supervision=0.1, iterations=4), tiny_data, tmp_path / "run", progress=False
    )
    rows = (tmp_path / "run" / "metrics.csv").read_text().splitlines()
    header, last = rows[0].split(","), rows[-1].split(",")
    assert float(last[header.index("mask_loss")]) > 0
    with pytest.raises(ValueError, match="needs a model with masks"):
        train(tiny_config(model="flow", mask_supervision=0.1), tiny_data, tmp_path / "flow")
    with pytest.raises(ValueError, match="local deltas need an SE3-Pose-Net"):
        train(tiny_config(model="se3net", local_deltas=True), tiny_data, tmp_path / "se3net")


def test_training_with_the_pair_balanced_flow_loss(tiny_data, tmp_path):
    result = train(
        tiny_config(flow_balance="pairs", iterations=4), tiny_data, tmp_path / "run", progress=False
    )
    assert np.isfinite(result["flow_mse_cm2"])
    config = json.loads((tmp_path / "run" / "config.json").read_text())
    assert config["train"]["flow_balance"] == "pairs"
    with pytest.raises(ValueError, match="flow_balance must be one of"):
        train(tiny_config(flow_balance="pixels"), tiny_data, tmp_path / "bad")


def test_training_with_the_link_relative_flow_loss_logs_it(tiny_data, tmp_path):
    result = train(
        tiny_config(link_flow_weight=1.0, iterations=4), tiny_data, tmp_path / "run", progress=False
    )
    assert np.isfinite(result["flow_mse_cm2"])
    rows = read_csv(tmp_path / "run" / "metrics.csv")
    assert all(float(row["link_flow_loss"]) > 0 for row in rows)


def test_preloaded_pairs_are_the_data_sets_pairs(tiny_data):
    data = FlowPairs(tiny_data, "train", resolution=(60, 80))
    keys = ("cloud", "true_flow", "control", "labels")
    pairs = preload_pairs(data, workers=0, progress=False, keys=keys)
    assert len(pairs["cloud"]) == len(data) and pairs["labels"].dtype == torch.uint8
    for i in (0, len(data) - 1):
        item = data[i]
        for key in keys:
            expected = item[key].to(torch.uint8) if key == "labels" else item[key]
            assert torch.equal(pairs[key][i], expected), (key, i)
    # over several loader batches (of 64), each pair lands in its own row
    numbered = [
        {"cloud": torch.full((3, 2, 2), float(i)), "labels": torch.tensor(i % 7)}
        for i in range(150)
    ]
    stacked = preload_pairs(numbered, 130, workers=0, progress=False, keys=("cloud", "labels"))
    assert torch.equal(stacked["cloud"][:, 0, 0, 0], torch.arange(130.0))
    assert torch.equal(stacked["labels"], (torch.arange(130) % 7).to(torch.uint8))
    with pytest.raises(ValueError, match="holds no pairs"):
        preload_pairs([], workers=0, progress=False, keys=keys)


@pytest.mark.parametrize("grid_stride", [1, 4])
def test_compactly_preloaded_pairs_give_the_data_sets_batches_and_loss(tiny_data, grid_stride):
    # clouds kept as depth, flow and labels on the loss's grid: the batch of each pair
    # is the data set's (noisy depth too), with zeros off the grid, and so is its loss
    data = FlowPairs(tiny_data, "train", resolution=(60, 80), depth_noise="scaled")
    keys = ("cloud", "next_cloud", "control", "flow", "joint_angles", "labels")
    store = PreloadedPairs(data, keys, limit=9, grid_stride=grid_stride, workers=0, progress=False)
    assert len(store) == 9 and "true_flow" not in store.stored
    assert store.stored["cloud"].shape == (9, 60, 80)
    assert store.stored["flow"].shape == (9, 3, 60 // grid_stride, 80 // grid_stride)
    idx = torch.tensor([7, 0, 3])
    batch = store.batch(idx)
    items = [data[int(i)] for i in idx]
    expected = {k: torch.stack([it[k] for it in items]) for k in keys}
    expected["labels"] = expected["labels"].to(torch.uint8)
    on_grid = torch.zeros(60, 80, dtype=torch.bool)
    on_grid[::grid_stride, ::grid_stride] = True
    for key in keys:
        want = expected[key]
        if key in ("flow", "labels"):
            want = torch.where(on_grid, want, torch.zeros((), dtype=want.dtype))
        assert batch[key].dtype == want.dtype and torch.equal(batch[key], want), key
    sizes = dict(control_dim=len(data.meta.control_names), joint_dim=len(data.meta.joint_names))
    model = make_model(
        "se3posenet", dc.replace(SMALL, num_masks=8, input_fold=grid_stride, **sizes)
    )
    with torch.no_grad():
        out = model(batch)
    full = training_loss(out, expected, mask_weight=0.1, grid_stride=grid_stride)
    compact = training_loss(out, batch, mask_weight=0.1, grid_stride=grid_stride)
    assert torch.equal(full["loss"], compact["loss"])


@pytest.mark.slow
def test_train_script_sets_the_resolution_width_local_deltas_and_mask_stride(tiny_data, tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parent.parent / "scripts" / "train.py"

    def run(*args):
        command = [sys.executable, str(script), "--model", "se3posenet", "--data", str(tiny_data)]
        return subprocess.run(command + [*args, "--quiet"], capture_output=True, text=True)

    done = run("--resolution", "120", "160", "--width", "4", "--iterations", "2",
               "--local-deltas", "--mask-stride", "2", "--out", str(tmp_path / "run"))  # fmt: skip
    assert done.returncode == 0, done.stderr
    config = json.loads((tmp_path / "run" / "config.json").read_text())
    assert config["train"]["resolution"] == [120, 160] and config["model"]["width"] == 4
    model, checkpoint = load_flow_model(tmp_path / "run" / "checkpoints" / "last.pt")
    assert tuple(checkpoint["train_config"]["resolution"]) == (120, 160)
    assert model.transition.config.local_deltas and config["model"]["local_deltas"]
    assert config["model"]["mask_stride"] == 2 and len(model.encoder.decoder.stages) == 4
    refused = run("--resolution", "100", "160", "--out", str(tmp_path / "bad"))
    assert refused.returncode == 2 and "does not divide" in refused.stderr


def test_checkpoints_of_another_model_or_version_are_refused(tiny_data, tmp_path):
    model = make_model("flow", SMALL)
    path = tmp_path / "flow.pt"
    save_flow_model(path, model, None, 3, tiny_config(model="flow"), SMALL)
    loaded, checkpoint = load_flow_model(path, "flow")
    assert checkpoint["iteration"] == 3 and not loaded.training
    with pytest.raises(CheckpointError, match="holds a flow, not a se3net"):
        load_flow_model(path, "se3net")
    data = torch.load(path, weights_only=False)
    data["format_version"] = 0
    torch.save(data, path)
    with pytest.raises(CheckpointError, match="format version 0"):
        load_flow_model(path)
    path.write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="cannot read"):
        load_flow_model(path)


class LabelMasks(torch.nn.Module):
    """Masks from the true labels through a fixed link -> mask map (a stand-in model)."""

    def __init__(self, mask_of_link):
        super().__init__()
        self.mask_of_link = torch.as_tensor(mask_of_link)

    def forward(self, batch):
        masks = self.mask_of_link[batch["labels"]]
        return {"masks": one_hot_masks(masks, 8)}


def test_mask_link_shares_find_how_the_masks_split_the_arm(tiny_data):
    data = FlowPairs(tiny_data, "all", resolution=(60, 80))
    segmented = mask_link_shares(LabelMasks(range(8)), data, examples=10)
    seen = segmented.sum(1) > 0
    assert seen[0] and seen[1:].sum() >= 4  # the background and most links are in view
    np.testing.assert_allclose(segmented[seen], np.eye(8)[seen])
    assert moving_parts(segmented) == seen[1:].sum()
    mask_of_link = np.array([0, 3, 3, 5, 5, 5, 5, 5])  # shoulder and the rest: two parts
    two_parts = mask_link_shares(LabelMasks(mask_of_link), data, examples=10)
    assert moving_parts(two_parts) == 2
    np.testing.assert_allclose(two_parts[seen, 5], (mask_of_link == 5)[seen])


class KnownPoses(LabelMasks):
    """Masks from the labels; each pose 10 cm along x from its link's centroid; every
    delta a turn about z by half of the pair's joint motion (Σ|Δq|)."""

    def forward(self, batch):
        out = super().forward(batch)
        weights = out["masks"] * (batch["cloud"][:, 2:3] > 0)
        centroids = (
            torch.einsum("bkhw,bihw->bki", weights, batch["cloud"])
            / weights.sum((-2, -1)).clamp_min(1e-9)[..., None]
        )
        k = out["masks"].shape[1]
        poses = torch.eye(3, 4).repeat(len(centroids), k, 1, 1)
        poses[..., 3] = centroids + torch.tensor([0.1, 0.0, 0.0])
        turn = (batch["next_joint_angles"] - batch["joint_angles"]).abs().sum(1) / 2
        params = torch.zeros(len(turn), k, 6)
        params[..., 5] = turn[:, None]
        return {**out, "poses": poses, "transforms": se3_from_params(params)}


def test_pose_geometry_reads_the_pose_centres_and_the_deltas_share_of_each_turn(tiny_data):
    data = FlowPairs(tiny_data, "all", resolution=(60, 80))
    found = pose_geometry(KnownPoses(range(8)), data, examples=len(data))
    seen = ~np.isnan(found["center_offset_m"][1:])
    assert seen.sum() >= 4
    np.testing.assert_allclose(found["center_offset_m"][1:][seen], 0.1, atol=1e-5)
    e1 = 3  # the tiny set has pairs in which only e1 turns; it turns links 4-7
    assert found["pairs"][e1] > 0
    recovered = found["rotation_recovered"][e1]
    assert np.all(np.isnan(recovered[: e1 + 1]))
    np.testing.assert_allclose(recovered[e1 + 1 :][~np.isnan(recovered[e1 + 1 :])], 0.5, atol=1e-3)
    by_hand = []
    for i in range(len(data)):
        moved = (data[i]["next_joint_angles"] - data[i]["joint_angles"]).abs()
        if moved[e1] > 0.02 and (moved < 0.002).sum() == 6:
            by_hand.append(float(data[i]["true_flow"].norm(dim=0).sum() / moved[e1]))
    assert found["visible_motion"][e1] == pytest.approx(np.median(by_hand)) and by_hand


def test_link_flow_ratios_are_one_for_no_motion_and_zero_for_the_truth(tiny_data):
    class TrueFlow(torch.nn.Module):
        def forward(self, batch):
            return {"flow": batch["true_flow"]}

    data = FlowPairs(tiny_data, "train", resolution=(60, 80))
    still = make_model("nomotion", SMALL)
    ratios, used = link_flow_ratios(still, data, examples=20)
    moved = ~np.isnan(ratios)
    assert used == 20 and moved.sum() >= 2
    np.testing.assert_allclose(ratios[moved], 1.0)  # No-Motion's error is the motion
    assert np.all(link_flow_ratios(TrueFlow(), data, examples=20)[0][moved] == 0)
    # the pairs in which only e1 (joint 3) moves: the tiny set has some (10 of 30)
    only, count = link_flow_ratios(still, data, examples=len(data), only_joints=[3])
    expected = 0
    for i in range(len(data)):
        step = (data[i]["next_joint_angles"] - data[i]["joint_angles"]).abs()
        others = torch.cat([step[:3], step[4:]])
        expected += bool(step[3] > 0.01 and others.max() < 0.002)
    assert count == expected > 0
    np.testing.assert_allclose(only[~np.isnan(only)], 1.0)


@pytest.mark.slow
def test_evaluate_script_writes_the_table_and_figures(tiny_data, tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    run = tmp_path / "run"
    train(tiny_config(model="se3posenet", iterations=4), tiny_data, run, progress=False)
    (run / "results.json").write_text(json.dumps({"train_seconds": 1.0}))
    still = tmp_path / "still"
    train(tiny_config(model="nomotion", iterations=1), tiny_data, still, progress=False)
    copy = export_flow_model(run / "checkpoints" / "last.pt", tmp_path / "copy.pt")
    script = Path(__file__).resolve().parent.parent / "scripts" / "evaluate_flow.py"
    out = tmp_path / "eval"
    result = subprocess.run(
        [
            sys.executable,
            str(script),
            "--checkpoint",
            str(run / "checkpoints" / "last.pt"),
            str(still / "checkpoints" / "last.pt"),
            str(copy),  # a second SE3-Pose-Net: both are named by their runs
            str(run / "checkpoints" / "best.pt"),  # a third: the run's best, named apart
            "--data",
            str(tiny_data),
            "--split",
            "train",
            "--horizon",
            "999",  # more steps than any sequence holds: as many as the longest one does
            "--out",
            str(out),
            "--json",
            str(out / "flow.json"),
            "--only-joints",
            "right_w0",
            "right_w1",
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stderr
    assert "| flow MSE (cm², ours) |" in result.stdout
    assert "SE3-Pose-Nets (run)" in result.stdout and "SE3-Pose-Nets (copy)" in result.stdout
    report = json.loads((out / "flow.json").read_text())
    still_error = report["flow"]["nomotion"]
    assert still_error["flow_mse_cm2"] > 0 and still_error["moving_points"] > 0
    # the same weights, the same figures: to float32 rounding, since two copies of the
    # weights in memory may take different kernels' summation orders (seen once in CI, a
    # relative difference of 1e-7)
    assert "se3posenet@run-best" in report["flow"]
    run_flow, copy_flow = report["flow"]["se3posenet@run"], report["flow"]["se3posenet@copy"]
    assert run_flow["moving_points"] == copy_flow["moving_points"]
    assert run_flow == pytest.approx(copy_flow, rel=1e-6)
    assert report["timing"]["se3posenet@run"]["samples_per_s"] > 0  # from its metrics.csv
    links = report["link_flow"]["se3posenet@run"]
    assert set(links) == {"all pairs", "only right_w0 right_w1"}
    assert links["all pairs"]["pairs"] > 0
    assert all(r is None or r >= 0 for r in links["all pairs"]["error_over_no_motion"].values())
    refused = subprocess.run(
        [sys.executable, str(script), "--checkpoint", str(copy), "--data", str(tiny_data),
         "--only-joints", "right_w9"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert refused.returncode == 2 and "has no joints ['right_w9']" in refused.stderr
    pairs = FlowPairs(tiny_data, "train")
    longest = (max(q.frames for q in pairs.sequences) - 1) // pairs.k
    assert "the most the data's sequences hold" in result.stdout
    assert len(report["rollouts"]["se3posenet@run"]["pose"]) == longest >= 1
    shares = np.array(report["masks"]["se3posenet@run"]["link_shares"])
    assert shares.shape == (8, 8) and 1 <= report["masks"]["se3posenet@run"]["moving_parts"] <= 7
    seen = shares.sum(1) > 0
    np.testing.assert_allclose(shares.sum(1)[seen], 1.0, atol=1e-3)
    for name in [
        "table.md",
        "rollout.png",
        "pose_consistency_se3posenet@run.png",
        "masks_se3posenet@copy.png",
    ]:
        assert (out / name).stat().st_size > 0


def bar_clouds(count: int, seed: int, size: int = 32) -> tuple[torch.Tensor, torch.Tensor]:
    """Clouds (count, 3, size, size) of a 2 cm wide bar through the image centre at 1 m,
    turned by a random angle in [-1, 1] rad; 0 off the bar."""
    angles = torch.empty(count).uniform_(-1, 1, generator=torch.Generator().manual_seed(seed))
    v, u = torch.meshgrid(
        torch.arange(size) - size / 2, torch.arange(size) - size / 2, indexing="ij"
    )
    x, y = u / size, v / size  # m at 1 m depth: a 1 m wide view
    across = (
        x[None] * -torch.sin(angles)[:, None, None] + y[None] * torch.cos(angles)[:, None, None]
    )
    on = across.abs() < 0.02
    clouds = torch.stack([x.expand_as(on) * on, y.expand_as(on) * on, on.float()], dim=1)
    return clouds, angles[:, None]


@pytest.mark.slow
def test_joint_readout_learns_an_angle_that_the_cloud_shows(tmp_path):
    from learned_systems.flow.readout import ReadoutConfig, fit_readout

    train_clouds, train_angles = bar_clouds(256, seed=0)
    val_clouds, val_angles = bar_clouds(64, seed=1)
    config = ReadoutConfig(width=4, fc_width=32, batch_size=32, iterations=300,
                           learning_rate=3e-3, eval_every=100, device="cpu")  # fmt: skip
    result = fit_readout(
        config,
        {"cloud": train_clouds, "joint_angles": train_angles},
        {"cloud": val_clouds, "joint_angles": val_angles},
        ["bar"],
        tmp_path,
        progress=False,
    )
    spread = np.degrees(val_angles.std().item())
    assert result["spread_deg"]["bar"] == pytest.approx(spread, rel=1e-5)
    # the bar's angle is in the cloud: the probe reads it to a small part of its spread
    assert result["rmse_deg"]["bar"] < 0.25 * spread
    rows = (tmp_path / "val.csv").read_text().splitlines()
    assert rows[0] == "iteration,bar_rmse_deg" and [r.split(",")[0] for r in rows[1:]] == [
        "100", "200", "300",
    ]  # fmt: skip
    assert float(rows[-1].split(",")[1]) == pytest.approx(result["rmse_deg"]["bar"], rel=1e-3)
    # a target the cloud does not show (here: noise) stays at its spread
    (tmp_path / "blind").mkdir()
    noise = torch.randn(256, 1, generator=torch.Generator().manual_seed(2))
    blind = fit_readout(
        config,
        {"cloud": train_clouds, "joint_angles": noise},
        {"cloud": val_clouds, "joint_angles": torch.randn(64, 1)},
        ["noise"],
        tmp_path / "blind",
        progress=False,
    )
    assert blind["rmse_deg"]["noise"] > 0.8 * blind["spread_deg"]["noise"]


@pytest.mark.slow
def test_readout_script_writes_its_run_folder_and_refuses_to_overwrite(tiny_data, tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parent.parent / "scripts" / "probe_joint_readout.py"
    command = [sys.executable, str(script), "--data", str(tiny_data), "--width", "4",
               "--iterations", "4", "--out", str(tmp_path / "run"), "--quiet"]  # fmt: skip
    done = subprocess.run(command, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    run = tmp_path / "run"
    for name in ("config.json", "metrics.csv", "val.csv", "checkpoints/last.pt", "readout.png"):
        assert (run / name).exists(), name
    result = json.loads((run / "results.json").read_text())
    joints = read_meta(tiny_data).joint_names
    assert list(result["rmse_deg"]) == joints and list(result["spread_deg"]) == joints
    assert all(np.isfinite(v) for v in result["rmse_deg"].values())
    assert "right_w0" in done.stdout and "run folder" in done.stdout
    # the checkpoint loads back into the probe that gave results.json's figures
    from learned_systems.common.checkpoints import CheckpointError
    from learned_systems.flow.datasets import FlowPairs
    from learned_systems.flow.readout import KEYS, load_readout
    from learned_systems.flow.training import preload_pairs

    probe = load_readout(run / "checkpoints" / "last.pt")
    assert probe.joint_names == joints
    val = preload_pairs(FlowPairs(tiny_data, "val", resolution=(60, 80)), keys=KEYS,
                        progress=False)  # fmt: skip
    assert probe.rmse_deg(val) == pytest.approx(list(result["rmse_deg"].values()), rel=1e-4)
    assert probe.joint_angles(val["cloud"][:3]).shape == (3, len(joints))
    torch.save({"model_state": probe.model.state_dict()}, tmp_path / "untagged.pt")
    with pytest.raises(CheckpointError, match="not a structdyn joint-readout"):
        load_readout(tmp_path / "untagged.pt")
    again = subprocess.run(command, capture_output=True, text=True)
    assert again.returncode == 2 and "already holds" in again.stderr
    no_iterations = [*command[:7], "0", "--out", str(tmp_path / "none")]  # --iterations 0
    refused = subprocess.run(no_iterations, capture_output=True, text=True)
    assert refused.returncode == 2 and "--iterations: must be 1 or more" in refused.stderr


def test_a_depth_noise_table_scores_noisy_inputs_against_the_true_flow(tiny_data):
    """Table 2.2's evaluation: the clouds are noisy, the targets are not. No-Motion, which
    ignores its input, scores the same with and without the noise; a model that reads
    its cloud does not."""
    from learned_systems.flow.evaluation import flow_table
    from learned_systems.flow.training import model_config

    config = model_config(tiny_config(model="flow"), read_meta(tiny_data))
    models = {"nomotion": make_model("nomotion", config), "flow": make_model("flow", config)}
    torch.manual_seed(0)
    for p in models["flow"].decoder.head.parameters():
        torch.nn.init.normal_(p, std=0.1)  # a flow that depends on the cloud
    plain = flow_table(models, tiny_data, (60, 80), "all")
    noisy = flow_table(models, tiny_data, (60, 80), "all", depth_noise="unscaled")
    assert noisy["nomotion"] == plain["nomotion"] and plain["nomotion"]["moving_points"] > 0
    assert noisy["flow"]["flow_mse_cm2"] != plain["flow"]["flow_mse_cm2"]
