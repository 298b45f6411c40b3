"""Every checkpoint structdyn writes, in one format: a dict saved by torch, tagged with
"format" (what it holds) and "format_version", written atomically (a temporary file
renamed over the target), and read back with a `CheckpointError` that names the file and
what was wrong with it.

    format                     holds                                  written by (scripts/)
    structdyn.flow-model       SE3-Nets, SE3-Pose-Nets, flow baselines  train.py
    structdyn.dynamics-net     Dynamics-Nets (the cart-pole's)          train_dynamics.py
    structdyn.ivg-agent        IVG, SVG(0) and MPO agents               train_ivg.py
    structdyn.ivg-replay       an agent run's replay, beside its agent  train_ivg.py
    structdyn.joint-readout    the joint-angle probe                    probe_joint_readout.py

Pure torch: the inference code (the Drake systems, the servo loops, the policy system)
loads its networks from here, not from the training modules.
"""

from __future__ import annotations

import dataclasses as dc
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING

import torch

from learned_systems.flow.networks import ModelConfig, make_model
from learned_systems.ivg.model import IVGConfig, IVGModel
from learned_systems.ivg.mpo import MPOModel

FLOW_MODEL, FLOW_MODEL_VERSION = "structdyn.flow-model", 1
DYNAMICS_NET, DYNAMICS_NET_VERSION = "structdyn.dynamics-net", 3
"""Version 3: the Recurrent transition reads the pose rate (version 2's Linear
checkpoints load as they are; its Recurrent ones are refused)."""
AGENT, AGENT_VERSION = "structdyn.ivg-agent", 1
REPLAY, REPLAY_VERSION = "structdyn.ivg-replay", 1
READOUT, READOUT_VERSION = "structdyn.joint-readout", 1

if TYPE_CHECKING:  # dynamics_nets finds its shipped files through diagrams (and Drake)
    from learned_systems.dynamics.networks import DynamicsNet


class CheckpointError(ValueError):
    """A file that is no checkpoint, or one of another kind, model or format version."""


def save_tagged(path: str | Path, kind: str, version: int, payload: dict) -> Path:
    """Writes `payload` tagged with `kind` and `version` to `path` (its folder made if
    missing) through a temporary file, so that a reader never sees half a file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_suffix(".tmp")
    torch.save({"format": kind, "format_version": version, **payload}, temporary)
    temporary.replace(path)
    return path


def read_tagged(
    path: str | Path, kind: str, versions: int | Iterable[int], what: str, device="cpu"
) -> dict:
    """The dict saved at `path` with "format" `kind` and a "format_version" among
    `versions`; CheckpointError (naming `what`) on an unreadable file, another format or
    version."""
    accepted = (versions,) if isinstance(versions, int) else tuple(versions)
    try:
        saved = torch.load(path, map_location=device, weights_only=False)
    except Exception as error:  # torch raises many kinds for a bad file
        raise CheckpointError(f"cannot read checkpoint {str(path)!r}: {error}") from error
    if not isinstance(saved, dict) or saved.get("format") != kind:
        raise CheckpointError(f"{str(path)!r} is not a structdyn {what}")
    if saved.get("format_version") not in accepted:
        raise CheckpointError(
            f"{str(path)!r} has format version {saved.get('format_version')}, this code "
            f"reads {' or '.join(map(str, accepted))}"
        )
    return saved


# ---- flow models (SE3-Nets, SE3-Pose-Nets, flow baselines) ----


def save_flow_model(
    path: str | Path,
    model,
    optimizer,
    iteration: int,
    train_config,
    mcfg: ModelConfig,
    data_generator: dict | None = None,
) -> Path:
    """A flow model's checkpoint: `train_config` (the run's `training.TrainConfig`, or
    it as a dict; its "model" names the network), the model's config and weights, the optimizer's
    state (None in an export) and the torch RNG, for an exact resume. `data_generator`:
    the training data's generator configuration (its meta.json's `generator`), kept so
    that users of the model know what it saw (`visuomotor.data_joint_box`)."""
    if dc.is_dataclass(train_config):
        train_config = dc.asdict(train_config)
    return save_tagged(
        path,
        FLOW_MODEL,
        FLOW_MODEL_VERSION,
        {
            "model_name": train_config["model"],
            "model_config": dc.asdict(mcfg),
            "train_config": dict(train_config),
            "data_generator": data_generator,
            "iteration": iteration,
            "model_state": model.state_dict(),
            "optimizer_state": optimizer.state_dict() if optimizer else None,
            "torch_rng": torch.get_rng_state(),
        },
    )


def load_flow_model(
    path: str | Path, model_name: str | tuple[str, ...] | None = None, device="cpu"
):
    """(model in eval mode, checkpoint dict); CheckpointError on a wrong file, or on a
    model other than `model_name` (one name, or a tuple of the names accepted)."""
    checkpoint = read_tagged(path, FLOW_MODEL, FLOW_MODEL_VERSION, "flow-model checkpoint", device)
    accepted = (model_name,) if isinstance(model_name, str) else model_name
    if accepted is not None and checkpoint["model_name"] not in accepted:
        raise CheckpointError(
            f"{str(path)!r} holds a {checkpoint['model_name']}, not a {' or '.join(accepted)}"
        )
    model = make_model(checkpoint["model_name"], ModelConfig(**checkpoint["model_config"]))
    model.load_state_dict(checkpoint["model_state"])
    return model.to(device).eval(), checkpoint


EXPORTABLE_FIELDS = ("input_fold", "mask_stride")
"""Model fields `export_flow_model` can change; the others a resume must keep."""


def export_flow_model(
    source: str | Path,
    target: str | Path,
    mask_stride: int | None = None,
    input_fold: int | None = None,
) -> Path:
    """Writes `source` without its optimizer state: a deployable, smaller checkpoint that
    loads as the original; a run resumed from it (a fine-tune) starts Adam afresh.
    `mask_stride`: the model rebuilt with that `ModelConfig.mask_stride`, keeping every
    weight it still has (a stride 2 drops the mask decoder's last stage; the 1x1 head
    keeps its weights when the channels match, as for the cpu presets' width): the start
    of a fine-tune at that stride. `input_fold` f (from an unfolded source): the model
    rebuilt to take clouds at f times its training resolution, folded
    (`ModelConfig.input_fold`), its first conv reading only the pixel of each f × f
    block that subsampling by f keeps (`fold_first_conv`): it computes on such a cloud
    exactly what the source computed on the cloud subsampled, the start of a fine-tune
    at full resolution that teaches it the other pixels."""
    model, checkpoint = load_flow_model(source)
    resolution = tuple(checkpoint["train_config"]["resolution"])
    changes = {} if mask_stride is None else {"mask_stride": mask_stride}
    if input_fold is not None:
        if checkpoint["model_config"].get("input_fold", 1) != 1:
            raise ValueError(f"{str(source)!r} is folded already; export an unfolded model")
        changes["input_fold"] = input_fold
        resolution = (resolution[0] * input_fold, resolution[1] * input_fold)
    train_config = {**checkpoint["train_config"], "resolution": list(resolution), **changes}
    mcfg = ModelConfig(**{**checkpoint["model_config"], **changes})
    if changes:
        weights = model.state_dict()
        model = make_model(checkpoint["model_name"], mcfg)
        wanted = model.state_dict()
        kept = {}
        for name, value in weights.items():
            if name not in wanted:
                continue
            if wanted[name].shape == value.shape:
                kept[name] = value
            elif input_fold and name.endswith("encoder.stages.0.0.weight"):  # first conv
                kept[name] = fold_first_conv(value, input_fold)
        model.load_state_dict(kept, strict=False)
    return save_flow_model(
        target,
        model,
        None,
        checkpoint["iteration"],
        train_config,
        mcfg,
        checkpoint.get("data_generator"),
    )


def fold_first_conv(weight: torch.Tensor, fold: int) -> torch.Tensor:
    """The weights (out, c·f², kh, kw) of a first conv on input folded by f
    (`networks.ConvEncoder`) that compute from the pixel (0, 0) of each block, channel
    c·f², what `weight` (out, c, kh, kw) computed from the input subsampled by f."""
    out, channels = weight.shape[:2]
    folded = weight.new_zeros(out, channels * fold * fold, *weight.shape[2:])
    folded[:, :: fold * fold] = weight
    return folded


# ---- Dynamics-Nets ----


def save_dynamics_net(
    path, model: DynamicsNet, iteration: int, optimizer=None, extra: dict | None = None
) -> Path:
    """A Dynamics-Net's checkpoint: its config and weights, the iteration and, to resume
    its training, the optimizer's state and the trainer's `extra` (its sampler and RNG
    states, `dynamics_training`)."""
    payload = {"config": dc.asdict(model.config), "model": model.state_dict()}
    payload.update(iteration=iteration, **(extra or {}))
    if optimizer is not None:
        payload["optimizer"] = optimizer.state_dict()
    return save_tagged(path, DYNAMICS_NET, DYNAMICS_NET_VERSION, payload)


DYNAMICS_NET_EARLIER_FIELDS = {
    "se3_kind": "axis_angle",
    "static_background": False,
    "detach_anchor": False,
    "transition_pose_weight": 0.0,
    "residual_part_weight": 0.0,
    "residual_part_start": 300,
    "pose_init_std": 0.0,
    "acceleration_scale": 1.0,
}
"""Fields added to DynamicsNetConfig since version 2: what checkpoints without them were
trained with, whatever the defaults become."""


def load_dynamics_net(path, device: str | torch.device = "cpu") -> DynamicsNet:
    """A trained DynamicsNet in eval mode; CheckpointError for a file torch cannot read,
    a checkpoint of another kind or format version."""
    payload = read_tagged(path, DYNAMICS_NET, (2, DYNAMICS_NET_VERSION), "Dynamics-Net", device)
    config = payload["config"]
    if payload["format_version"] == 2 and config["transition"] != "linear":
        raise CheckpointError(
            f"{str(path)!r} has format version 2 and a {config['transition']} transition; "
            f"this code reads version {DYNAMICS_NET_VERSION} and version 2's Linear ones"
        )
    from learned_systems.dynamics.networks import DynamicsNet, DynamicsNetConfig

    config = {**DYNAMICS_NET_EARLIER_FIELDS, **config}
    config["pose_origin"] = tuple(config["pose_origin"])
    model = DynamicsNet(DynamicsNetConfig(**config))
    model.load_state_dict(payload["model"])
    return model.to(device).eval()


# ---- IVG, SVG(0) and MPO agents ----


def make_agent(config: IVGConfig) -> IVGModel | MPOModel:
    """The agent's networks: IVG's model (IVG(N), SVG(0)) or MPO's (`IVGConfig.agent`)."""
    return MPOModel(config) if config.agent == "mpo" else IVGModel(config)


def read_agent_checkpoint(path: str | Path) -> dict:
    """An agent run's checkpoint (config, task, learner state, counters, random states)."""
    return read_tagged(path, AGENT, AGENT_VERSION, "IVG checkpoint")


def load_agent(path: str | Path) -> tuple[IVGModel | MPOModel, dict]:
    """(trained model in eval mode, checkpoint) from an agent run's checkpoint file."""
    checkpoint = read_agent_checkpoint(path)
    model = make_agent(IVGConfig(**checkpoint["config"]))
    model.load_state_dict(checkpoint["learner"]["model"])
    return model.eval(), checkpoint
