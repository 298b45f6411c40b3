"""Named configurations, one style for every config family: a module's `PRESETS` dict of
dataclass instances (flow training, IVG agents, MPPI), read through `preset`."""

from __future__ import annotations

import dataclasses as dc
from collections.abc import Mapping
from typing import TypeVar

Config = TypeVar("Config")


def preset(presets: Mapping[str, Config], name: str, **overrides) -> Config:
    """The preset `name` of `presets` with the fields `overrides` replaced; ValueError
    naming the known presets, or the fields the config does not have."""
    if name not in presets:
        raise ValueError(f"unknown preset {name!r}; known: {', '.join(presets)}")
    config = presets[name]
    unknown = set(overrides) - {field.name for field in dc.fields(config)}
    if unknown:
        raise ValueError(f"{type(config).__name__} has no field {', '.join(sorted(unknown))}")
    return dc.replace(config, **overrides)
