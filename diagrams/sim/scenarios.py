"""Typed scenarios, loaded from `diagrams/scenarios/NAME.yaml` with Drake's yaml_load_typed.

In the style of Drake's `hardware_sim`: a scenario names the plant configuration, the model
directives, the cameras, the arm driver and the visual variant; `make_station` turns it into
one Diagram.
"""

import copy
import dataclasses as dc
from pathlib import Path

import yaml
from pydrake.common.schema import Transform
from pydrake.common.yaml import yaml_load_typed
from pydrake.multibody.parsing import AddModel, AddWeld, ModelDirective
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.sensors import CameraConfig

SCENARIO_DIR = Path(__file__).resolve().parents[1] / "scenarios"
VISUAL_VARIANTS = ("primitive", "realistic")


class ScenarioError(ValueError):
    """A scenario that cannot be loaded or built; the message names the problem."""


@dc.dataclass
class PdGains:
    """Gains of one PD-controlled actuator: kp (N·m/rad or N/m), kd (N·m·s/rad or N·s/m)."""

    kp: float = 300.0
    kd: float = 20.0


@dc.dataclass
class JointVelocityDriverConfig:
    """Joint-velocity commands (rad/s) for `joints`, integrated every `control_period` (s)
    into position targets clamped to the joint limits, and tracked by the plant's PD
    actuators. Every other actuated joint of the plant holds its initial position."""

    joints: list[str] = dc.field(default_factory=list)
    control_period: float = 0.002
    velocity_scale: float = 1.0
    """Fraction of each joint's velocity limit that a command is clipped to."""


@dc.dataclass
class Scenario:
    """One simulated set-up. Units are SI; angles in YAML `!Rpy` blocks are degrees."""

    name: str = ""
    random_seed: int = 0
    visual_variant: str = "primitive"
    """'primitive' (boxes and cylinders) or 'realistic' (decimated robosuite meshes)."""
    mesh_decimation: float = 0.9
    """Fraction of the triangles removed from the realistic meshes."""
    plant_config: MultibodyPlantConfig = dc.field(default_factory=MultibodyPlantConfig)
    directives: list[ModelDirective] = dc.field(default_factory=list)
    initial_positions: dict[str, float] = dc.field(default_factory=dict)
    """Joint name -> initial position (rad or m); also the hold target of undriven joints."""
    gains: dict[str, PdGains] = dc.field(default_factory=dict)
    """Joint name -> PD gains; joints not named use `default_gains`."""
    force_joints: list[str] = dc.field(default_factory=list)
    """Joints whose actuators take the plant's actuation input as a force or torque, with
    no PD gains (e.g. the cart-pole's slider); every other actuator is PD-controlled."""
    default_gains: PdGains = dc.field(default_factory=PdGains)
    driver: JointVelocityDriverConfig = dc.field(default_factory=JointVelocityDriverConfig)
    gravity_compensation: bool = True
    """Feed gravity-cancelling torques to every actuator (as the real robots do)."""
    labelled_joints: list[str] = dc.field(default_factory=list)
    """Label k (1-based) marks every body moved by labelled_joints[k-1] and by no later one;
    every other body and the background have label 0."""
    cameras: dict[str, CameraConfig] = dc.field(default_factory=dict)


def available_scenarios() -> list[str]:
    """Names of the scenarios shipped in `diagrams/scenarios/`."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))


def load_scenario(name_or_path: str | Path) -> Scenario:
    """Loads a scenario by name (a file in `diagrams/scenarios/`) or by YAML path.

    Raises ScenarioError naming the problem for an unknown name, a malformed file or a
    field of the wrong type.
    """
    path = Path(name_or_path)
    if path.suffix not in (".yaml", ".yml"):
        path = SCENARIO_DIR / f"{name_or_path}.yaml"
        if not path.exists():
            raise ScenarioError(
                f"unknown scenario {str(name_or_path)!r}; available: "
                f"{', '.join(available_scenarios())}"
            )
    elif not path.exists():
        raise ScenarioError(f"scenario file {str(path)!r} does not exist")
    try:
        scenario = yaml_load_typed(schema=Scenario, filename=str(path))
    except Exception as error:  # yaml_load_typed raises RuntimeError/ValueError/YAMLError
        where = _locate_bad_field(path.read_text())
        at = f" (at {where})" if where else ""
        raise ScenarioError(f"cannot load scenario {str(path)!r}{at}: {error}") from error
    if not scenario.name:
        scenario.name = path.stem
    validate_scenario(scenario)
    return scenario


def validate_scenario(scenario: Scenario) -> None:
    """Checks what yaml_load_typed cannot: value ranges and consistency."""
    if scenario.visual_variant not in VISUAL_VARIANTS:
        raise ScenarioError(
            f"visual_variant must be one of {VISUAL_VARIANTS}, not {scenario.visual_variant!r}"
        )
    if not 0.0 <= scenario.mesh_decimation < 1.0:
        raise ScenarioError(f"mesh_decimation must be in [0, 1), not {scenario.mesh_decimation}")
    if scenario.driver.control_period <= 0:
        raise ScenarioError("driver.control_period must be positive")
    if not 0.0 < scenario.driver.velocity_scale <= 1.0:
        raise ScenarioError("driver.velocity_scale must be in (0, 1]")
    if len(set(scenario.driver.joints)) != len(scenario.driver.joints):
        raise ScenarioError(f"driver.joints repeats a joint: {scenario.driver.joints}")
    for name, camera in scenario.cameras.items():
        if camera.width <= 0 or camera.height <= 0:
            raise ScenarioError(f"camera {name!r} has a non-positive image size")
        if not camera.fps > 0:
            raise ScenarioError(f"cameras.{name}.fps must be positive, not {camera.fps}")


def with_model(
    scenario: Scenario, name: str, file: str, weld_link: str | None = None, position=(0, 0, 0)
) -> Scenario:
    """A copy of the scenario with model `name` from `file` (a package URL) added: its
    bodies free, or with `weld_link` welded to the world at `position` (m)."""
    scenario = copy.deepcopy(scenario)
    scenario.directives.append(ModelDirective(add_model=AddModel(name=name, file=file)))
    if weld_link is not None:
        weld = AddWeld(
            parent="world", child=f"{name}::{weld_link}", X_PC=Transform(translation=list(position))
        )
        scenario.directives.append(ModelDirective(add_weld=weld))
    return scenario


class _Tagged:
    """A YAML node with a tag (e.g. `!Rpy`), kept so that it can be written back."""

    def __init__(self, tag: str, value):
        self.tag, self.value = tag, value


class _TagLoader(yaml.SafeLoader):
    pass


class _TagDumper(yaml.SafeDumper):
    pass


def _construct_tagged(loader, suffix, node):
    if isinstance(node, yaml.MappingNode):
        value = loader.construct_mapping(node, deep=True)
    elif isinstance(node, yaml.SequenceNode):
        value = loader.construct_sequence(node, deep=True)
    else:
        value = loader.construct_scalar(node)
    return _Tagged("!" + suffix, value)


def _represent_tagged(dumper, tagged: _Tagged):
    if isinstance(tagged.value, dict):
        return dumper.represent_mapping(tagged.tag, tagged.value)
    if isinstance(tagged.value, list):
        return dumper.represent_sequence(tagged.tag, tagged.value)
    return dumper.represent_scalar(tagged.tag, tagged.value)


_TagLoader.add_multi_constructor("!", _construct_tagged)
_TagDumper.add_representer(_Tagged, _represent_tagged)


def _locate_bad_field(text: str) -> str | None:
    """The dotted path of the first field that fails to load on its own (for messages),
    or None when the text is not even YAML or no single field is to blame."""
    try:
        data = yaml.load(text, Loader=_TagLoader)
    except yaml.YAMLError:
        return None
    if not isinstance(data, dict):
        return None

    def fails(tree) -> bool:
        try:
            yaml_load_typed(schema=Scenario, data=yaml.dump(tree, Dumper=_TagDumper))
        except Exception:
            return True
        return False

    def search(prefix: list[str], value) -> str | None:
        if not isinstance(value, dict):
            return ".".join(prefix)
        for key, child in value.items():
            tree = child
            for name in reversed([*prefix, key]):
                tree = {name: tree}
            if fails(tree):
                return search([*prefix, key], child)
        return ".".join(prefix) or None

    return search([], data)
