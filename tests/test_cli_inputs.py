"""Bad command-line inputs: each script refuses them with a one-line error that names the
argument, exit code 2, before building a diagram or writing anything."""

import importlib.util
from pathlib import Path

import pytest

SCRIPTS = Path(__file__).parents[1] / "scripts"


def script(name: str):
    spec = importlib.util.spec_from_file_location(f"script_{name}", SCRIPTS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


Q = "0,-0.5,0,1.2,0,0.8,0"
SERVO = [
    (["--tasks", "0"], "--tasks: must be 1 or more"),
    (["--tasks", "-3"], "--tasks: must be 1 or more"),
    (["--tasks", "2", "--steps", "0"], "--steps: must be 1 or more"),
    (["--tasks", "2", "--threads", "0"], "--threads: must be 1 or more"),
    (["--tasks", "2", "--realtime", "-1"], "--realtime: must be 0 or more"),
    (["--tasks", "2", "--max-speed", "0"], "--max-speed: must be positive"),
    (["--tasks", "2", "--error-deg", "inf"], "--error-deg: expected a finite number"),
    (["--tasks", "2", "--controlled-joints", "8"], "--controlled-joints: the arm has 7"),
    (["--tasks", "2", "--device", "tpu"], "--device: unknown device"),
    (["--tasks", "2", "--device", "cuda"], "--device: device 'cuda' asked for"),
    (["--tasks", "2", "--checkpoint", "missing.pt"], "--checkpoint: no such file"),
    (["--tasks", "2", "--out", "README_FILE"], "--out: "),
    (["--start-q", "1,2,3", "--goal-q", Q], "--start-q: expected 7 comma-separated"),
    (["--start-q", "nan,0,0,1,0,1,0", "--goal-q", Q], "--start-q: expected a finite number"),
    (["--start-q", Q, "--goal-q", "0,-0.5,0,9,0,0.8,0"], "--goal-q: outside the joint limits"),
    (["--start-q", Q], "give --start-q and --goal-q"),
    # a flag written in part is refused, not read as the one it begins (--log-image-period)
    (["--tasks", "2", "--log", "RUN"], "unrecognized arguments: --log"),
]
TRAIN = [
    (["--model", "se3posenet", "--data", "missing", "--out", "RUN"], "--data: "),
    (["--model", "se3posenet", "--data", "DATA", "--out", "README_FILE"], "--out: "),
    (["--model", "se3posenet", "--data", "DATA", "--out", "RUN", "--resume"], "--resume: "),
    (
        ["--model", "se3posenet", "--data", "DATA", "--out", "RUN", "--iterations", "0"],
        "--iterations",
    ),
    (
        ["--model", "se3posenet", "--data", "DATA", "--out", "RUN", "--learning-rate", "nan"],
        "--learning-rate",
    ),
    (["--model", "se3posenet", "--data", "DATA", "--out", "RUN", "--width", "-4"], "--width"),
    (["--model", "se3posenet", "--data", "DATA", "--out", "RUN", "--device", "cuda"], "--device"),
    (["--model", "se3posenet", "--data", "DATA", "--out", "RUN", "--threads", "0"], "--threads"),
]
GENERATE = [
    (["--frames", "10", "--camera-fraction", "2", "--out", "RUN"], "--camera-fraction: must be"),
    (["--frames", "10", "--seed", "-4", "--out", "RUN"], "--seed: must be 0 or more"),
    (["--frames", "0", "--out", "RUN"], "--frames: must be 1 or more"),
    (["--frames", "10", "--workers", "0", "--out", "RUN"], "--workers: must be 1 or more"),
    (["--frames", "10", "--ray-address", "auto", "--out", "RUN"], "--ray-address: runs Ray"),
    (
        ["--frames", "10", "--workers", "2", "--ray-address", "head", "--out", "RUN"],
        "--ray-address: expected auto or HOST:PORT",
    ),
    (["--frames", "10", "--fps", "-30", "--out", "RUN"], "--fps: must be positive"),
    (["--frames", "10", "--out", "README_FILE"], "--out: "),
    (["--frames", "10", "--joint-range", "0", "--out", "RUN"], "--joint-range: must be positive"),
    (
        ["--frames", "10", "--push-force", "0", "1", "--out", "RUN"],
        "--push-force: must be positive",
    ),
    (
        ["--scenario", "boxes_single", "--frames", "10", "--push-force", "2", "1", "--out", "RUN"],
        "--push-force: LOW must not exceed HIGH",
    ),
]


SIMULATE = [
    (["--duration", "0"], "--duration: must be positive"),
    (["--realtime", "-2"], "--realtime: must be 0 or more"),
    (["--log-period", "nan"], "--log-period: expected a finite number"),
    (["--out", "README_FILE"], "--out: "),
]
TABLETOP = [
    (["--episodes", "0"], "--episodes: must be 1 or more"),
    (["--episode-steps", "-5"], "--episode-steps: must be 1 or more"),
    (["--out", "README_FILE"], "--out: "),
]
TRAIN_IVG = [
    (["--env-steps", "0", "--out", "RUN"], "--env-steps: must be 1 or more"),
    (["--actors", "-1", "--out", "RUN"], "--actors: must be 0 or more"),
    (["--actors", "0", "--ray-address", "auto", "--out", "RUN"], "--ray-address: runs Ray"),
    (["--hours", "0", "--out", "RUN"], "--hours: must be positive"),
    (["--device", "cuda", "--out", "RUN"], "--device: "),
    (["--resume", "--out", "RUN"], "--resume: "),
    (["--learning-rate", "0", "--out", "RUN"], "--learning-rate: must be positive"),
    (["--eval-every", "9", "--eval-episodes", "0", "--out", "RUN"], "--eval-every: each"),
]
EVALUATE_POLICY = [
    (["--checkpoint", "missing.pt"], "--checkpoint: no such file"),
    (["--checkpoint", "README_FILE", "--episodes", "0"], "--episodes: must be 1 or more"),
    (["--checkpoint", "README_FILE", "--device", "tpu"], "--device: unknown device"),
]
EVALUATE_FLOW = [
    (["--checkpoint", "missing.pt", "--data", "DATA"], "--checkpoint: no such file"),
    (["--checkpoint", "README_FILE", "--data", "DATA", "--horizon", "0"], "--horizon: must be 1"),
    (["--checkpoint", "README_FILE", "--data", "DATA", "--device", "cuda:x"], "--device: unknown"),
]
TRAIN_DYNAMICS = [
    (["--data", "DATA", "--out", "RUN", "--iterations", "0"], "--iterations: must be 1 or more"),
    (["--data", "DATA", "--out", "RUN", "--width", "0"], "--width: must be 1 or more"),
    (
        ["--data", "DATA", "--out", "RUN", "--warmup-iterations", "-1"],
        "--warmup-iterations: must be 0 or more",
    ),
    (["--data", "DATA", "--out", "RUN", "--mask-supervision", "nan"], "--mask-supervision: "),
    (["--data", "DATA", "--out", "RUN", "--encoder-from", "missing.pt"], "--encoder-from: no such"),
    (["--data", "DATA", "--out", "README_FILE"], "--out: "),
    (["--data", "DATA", "--out", "RUN", "--resume"], "--resume: "),
    (["--data", "DATA", "--out", "RUN", "--device", "tpu"], "--device: unknown device"),
]
PROBE_JOINT_READOUT = [
    (["--data", "DATA", "--out", "RUN", "--iterations", "0"], "--iterations: must be 1 or more"),
    (["--data", "DATA", "--out", "RUN", "--resolution", "60", "-80"], "--resolution: "),
    (["--data", "DATA", "--out", "RUN", "--device", "cuda"], "--device: "),
]
PLOT_LEARNING_CURVES = [
    (["DATA", "--out", "RUN/c.png", "--smooth", "0"], "--smooth: must be 1 or more"),
    (["DATA", "--out", "DATA"], "--out: "),
]
MCAP_RECOVER = [
    (["missing.mcap", "RUN/log.mcap"], "source: no such file"),
    (["README_FILE", "DATA"], "target: "),
]
CARTPOLE_MPPI = [
    (["--runs", "0"], "--runs: must be 1 or more"),
    (["--rate-gain", "0"], "--rate-gain: must be in (0, 1]"),
    (["--exact-effective-fraction", "1.5"], "--exact-effective-fraction: must be in (0, 1]"),
    (["--linear-checkpoint", "missing.pt"], "--linear-checkpoint: no such file"),
    (["--device", "tpu"], "--device: unknown device"),
]
IVG_REDUCTIONS = [
    (["--episodes", "0", "--out", "RUN"], "--episodes: must be 1 or more"),
    (["--seed", "-1", "--out", "RUN"], "--seed: must be 0 or more"),
    (["--out", "README_FILE"], "--out: "),
    (["--device", "tpu", "--out", "RUN"], "--device: unknown device"),
]
BENCH = [
    (["--frames", "0"], "--frames: must be 1 or more"),
    (["--duration", "inf"], "--duration: expected a finite number"),
]

PROBE_DYNAMICS = [
    (["--log", "missing.mcap"], "--log: no such file"),
    (["--steps", "0"], "--steps: must be 1 or more"),
    (["--force", "0"], "--force: must be positive"),
    (["--out", "README_FILE"], "--out: "),
]


def resolved(args: list[str], tmp_path: Path) -> list[str]:
    """The arguments with the placeholders for a file, a data set and a run folder."""
    (tmp_path / "a_file").write_text("not a folder")
    (tmp_path / "data").mkdir(exist_ok=True)
    (tmp_path / "data" / "meta.json").write_text("{}")
    names = {"README_FILE": tmp_path / "a_file", "DATA": tmp_path / "data", "RUN": tmp_path / "run"}
    return [str(names.get(a, a)) for a in args]


@pytest.mark.parametrize(
    "name, args, message",
    [("servo", *case) for case in SERVO]
    + [("train", *case) for case in TRAIN]
    + [("generate_data", *case) for case in GENERATE]
    + [("simulate", *case) for case in SIMULATE]
    + [("tabletop", *case) for case in TABLETOP]
    + [("train_ivg", *case) for case in TRAIN_IVG]
    + [("evaluate_policy", *case) for case in EVALUATE_POLICY]
    + [("evaluate_flow", *case) for case in EVALUATE_FLOW]
    + [("train_dynamics", *case) for case in TRAIN_DYNAMICS]
    + [("probe_joint_readout", *case) for case in PROBE_JOINT_READOUT]
    + [("probe_dynamics", *case) for case in PROBE_DYNAMICS]
    + [("plot_learning_curves", *case) for case in PLOT_LEARNING_CURVES]
    + [("mcap_recover", *case) for case in MCAP_RECOVER]
    + [("cartpole_mppi", *case) for case in CARTPOLE_MPPI]
    + [("ivg_reductions", *case) for case in IVG_REDUCTIONS]
    + [("bench", *case) for case in BENCH],
)
def test_a_bad_argument_is_a_one_line_error_with_exit_code_2(name, args, message, tmp_path, capsys):
    module = script(name)
    entry = module.parse_args if hasattr(module, "parse_args") else module.main
    with pytest.raises(SystemExit) as exit_info:
        entry(resolved(args, tmp_path))
    assert exit_info.value.code == 2
    error = capsys.readouterr().err.strip().splitlines()[-1]
    assert message in error
    assert not (tmp_path / "run").exists()


def test_negative_joint_angles_parse_after_a_space():
    args = script("servo").parse_args(["--start-q", "-0.3,-0.5,0,1.2,0,0.8,0", "--goal-q", Q])
    assert args.start_q[:2] == [-0.3, -0.5]


def test_train_flags_change_the_preset_as_the_documented_recipes_say(tmp_path):
    from learned_systems.common.presets import preset
    from learned_systems.flow.training import PRESETS

    data, run = resolved(["DATA", "RUN"], tmp_path)
    recipe = ["--model", "se3posenet", "--data", data, "--out", run, "--config", "cpu_servo"]
    recipe += ["--mask-mean-centers", "--no-center-offsets", "--resolution", "120", "160"]
    recipe += ["--kernel-sizes", "9", "7", "5", "3", "3", "--link-flow-weight", "0.02"]
    config = script("train").parse_args(recipe).train_config
    expected = preset(
        PRESETS,
        "cpu_servo",
        model="se3posenet",
        mask_mean_centers=True,
        center_offsets=False,
        resolution=(120, 160),
        kernel_sizes=(9, 7, 5, 3, 3),
        link_flow_weight=0.02,
    )
    assert config == expected
    plain = script("train").parse_args(recipe[:8]).train_config
    assert plain == preset(PRESETS, "cpu_servo", model="se3posenet")


def test_config_flags_are_derived_from_the_dataclass_fields():
    import argparse
    import dataclasses as dc

    from diagrams.cli import add_config_arguments, config_changes, positive_int

    @dc.dataclass
    class Toy:
        steps: int = 3
        """How many steps, 1 or more (100% of them)."""
        size: tuple[int, int] = (4, 5)
        """(H, W) in pixels."""
        mode: str = "a"
        fast: bool = False
        """Go fast."""
        careful: bool = True

    parser = argparse.ArgumentParser()
    names = add_config_arguments(
        parser,
        Toy,
        {"steps": positive_int, "size": positive_int, "mode": ["a", "b"]}
        | {"fast": None, "careful": None},
    )
    assert config_changes(parser.parse_args([]), names) == {}
    given = parser.parse_args(["--steps", "7", "--size", "2", "3", "--fast", "--no-careful"])
    assert config_changes(given, names) == {
        "steps": 7,
        "size": (2, 3),
        "fast": True,
        "careful": False,
    }
    assert "How many steps" in parser.format_help() and "(H, W) in pixels" in parser.format_help()
    for bad in (["--steps", "0"], ["--size", "2"], ["--mode", "c"]):
        with pytest.raises(SystemExit):
            parser.parse_args(bad)


def test_train_dynamics_flags_set_the_fields_a_recipe_names(tmp_path):
    from learned_systems.dynamics.networks import DynamicsNetConfig

    data, run = resolved(["DATA", "RUN"], tmp_path)
    recipe = ["--data", data, "--transition", "linear", "--iterations", "1200"]
    recipe += ["--warmup-iterations", "1200", "--learning-rate", "5e-4", "--width", "4"]
    recipe += ["--static-background", "--mask-supervision", "0.5", "--pose-init-std", "0.01"]
    args = script("train_dynamics").parse_args([*recipe, "--out", run])
    assert DynamicsNetConfig(**args.model_changes) == DynamicsNetConfig(
        transition="linear",
        warmup_iterations=1200,
        width=4,
        static_background=True,
        mask_supervision=0.5,
        pose_init_std=0.01,
    )
    assert args.learning_rate == 5e-4 and args.iterations == 1200
