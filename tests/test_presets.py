"""Named configurations: one `preset` for every family."""

import pytest

from learned_systems.common.presets import preset
from learned_systems.dynamics.cartpole_control import MPPI_PRESETS
from learned_systems.flow.training import PRESETS as FLOW_PRESETS
from learned_systems.ivg.model import PRESETS as IVG_PRESETS


@pytest.mark.parametrize("presets", [FLOW_PRESETS, IVG_PRESETS, MPPI_PRESETS])
def test_every_family_reads_its_presets_through_one_function(presets):
    for name, config in presets.items():
        assert preset(presets, name) == config
        assert preset(presets, name) is not config  # a copy: the preset stays as it is


def test_an_override_replaces_one_field_and_a_bad_name_or_field_is_refused():
    tuned = preset(FLOW_PRESETS, "cpu", learning_rate=3e-4)
    assert tuned.learning_rate == 3e-4 and tuned.iterations == FLOW_PRESETS["cpu"].iterations
    with pytest.raises(ValueError, match="unknown preset 'gpu'; known: paper, cpu"):
        preset(FLOW_PRESETS, "gpu")
    with pytest.raises(ValueError, match="has no field lr"):
        preset(FLOW_PRESETS, "cpu", lr=1e-4)
