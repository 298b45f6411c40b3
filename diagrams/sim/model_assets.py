"""Where the robot and scene models live, and parsers that find them.

Models ship in the repository's `models/` folder as the ROS-style package `structdyn`
(`package://structdyn/baxter/baxter.urdf`, ...). The realistic visual variant is a derived
package, `structdyn_realistic`, generated into a cache folder on first use (see
`diagrams.sim.realistic_models`); it holds the same files with mesh visuals.
"""

from __future__ import annotations

import copy
import os
from pathlib import Path

from pydrake.multibody.parsing import ModelDirective, Parser
from pydrake.multibody.plant import MultibodyPlant

MODELS_DIR = Path(__file__).resolve().parents[2] / "models"
PACKAGE = "structdyn"
REALISTIC_PACKAGE = "structdyn_realistic"


def cache_dir() -> Path:
    """Folder for derived assets: $STRUCTDYN_CACHE, else $XDG_CACHE_HOME/structdyn,
    else ~/.cache/structdyn."""
    if "STRUCTDYN_CACHE" in os.environ:
        return Path(os.environ["STRUCTDYN_CACHE"])
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache"))
    return base / "structdyn"


def make_parser(plant: MultibodyPlant, realistic_package: Path | None = None) -> Parser:
    """A Parser that resolves `package://structdyn/...` (and, where given, the realistic
    package folder as `package://structdyn_realistic/...`)."""
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(MODELS_DIR / "package.xml"))
    if realistic_package is not None:
        parser.package_map().AddPackageXml(str(realistic_package / "package.xml"))
    return parser


def to_realistic(directives: list[ModelDirective], realistic_package: Path) -> list[ModelDirective]:
    """The directives with every `package://structdyn/X` model that has a realistic twin
    replaced by `package://structdyn_realistic/X`; the kinematics are the same."""
    prefix = f"package://{PACKAGE}/"
    result = []
    for directive in directives:
        directive = copy.deepcopy(directive)
        model = directive.add_model
        if model is not None and model.file.startswith(prefix):
            relative = model.file[len(prefix) :]
            if (realistic_package / relative).exists():
                model.file = f"package://{REALISTIC_PACKAGE}/{relative}"
        result.append(directive)
    return result
