"""scripts/export_checkpoint.py: what models/checkpoints/ ships, from a run's checkpoint."""

import importlib.util
from pathlib import Path

import torch

from learned_systems.common.checkpoints import load_dynamics_net, load_flow_model
from learned_systems.dynamics.networks import SHIPPED_DYNAMICS_NET
from learned_systems.visuomotor.loop import SHIPPED_CHECKPOINT

SCRIPT = Path(__file__).parents[1] / "scripts" / "export_checkpoint.py"
spec = importlib.util.spec_from_file_location("export_script", SCRIPT)
export = importlib.util.module_from_spec(spec)
spec.loader.exec_module(export)


def test_both_kinds_export_to_the_same_weights_without_optimizer_state(tmp_path):
    flow, dynamics = tmp_path / "a" / "flow.pt", tmp_path / "dyn.pt"
    assert export.main([str(SHIPPED_CHECKPOINT), str(flow)]) == 0
    assert export.main([str(SHIPPED_DYNAMICS_NET), str(dynamics)]) == 0
    (original, _), (exported, saved) = load_flow_model(SHIPPED_CHECKPOINT), load_flow_model(flow)
    assert saved["optimizer_state"] is None
    for a, b in zip(original.state_dict().values(), exported.state_dict().values(), strict=True):
        torch.testing.assert_close(a, b)
    before, after = load_dynamics_net(SHIPPED_DYNAMICS_NET), load_dynamics_net(dynamics)
    for a, b in zip(before.state_dict().values(), after.state_dict().values(), strict=True):
        torch.testing.assert_close(a, b)


def test_a_file_that_is_no_checkpoint_is_refused_and_nothing_is_written(tmp_path, capsys):
    bad = tmp_path / "bad.pt"
    bad.write_text("not a checkpoint")
    assert export.main([str(bad), str(tmp_path / "out.pt")]) == 2
    assert "cannot read" in capsys.readouterr().err
    assert not (tmp_path / "out.pt").exists()
