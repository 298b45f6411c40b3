"""Diagnostics of a cart-pole Dynamics-Net in its own pose space, against the plant: how
its predicted poses answer the force, where it holds the pole still, and how well it
predicts along the states a closed loop visited. Each compares the model's open-loop
rollout with the model's own encodings of the camera's views of the plant's true states
(`CameraPoses`), so that a model that predicts well can be told from one that controls
well (thesis 3.7)."""

from __future__ import annotations

import functools

import numpy as np
import torch

from diagrams.cartpole.scene import DT, upright_state
from learned_systems.dynamics.cartpole_control import CameraPoses, ExactCartPole


def rollout_poses(
    model, previous_pose: torch.Tensor, pose: torch.Tensor, forces: np.ndarray
) -> torch.Tensor:
    """The poses (T, P) the model predicts for T steps of `forces` (T,) in N, from its state
    at two consecutive encoded frames (as `PoseStateEstimator` starts it)."""
    transition, scale = model.transition, model.config.control_scale
    with torch.no_grad():
        state = transition.initial_state(previous_pose[None], pose[None])
        poses = []
        for force in forces:
            control = torch.tensor([[float(force) * scale]], device=pose.device)
            state = transition(state, control)
            poses.append(state[0, : transition.config.pose_dim])
    return torch.stack(poses)


@functools.cache
def exact_cartpole() -> ExactCartPole:
    """The plant's exact step, built once (it reads the plant: 0.1 s a build)."""
    return ExactCartPole()


def plant_states(start: np.ndarray, forces: np.ndarray) -> np.ndarray:
    """The plant's states (T, 4) after each of `forces` (T,) from `start` (ExactCartPole)."""
    exact, state, states = exact_cartpole(), torch.tensor(start, dtype=torch.float64)[None], []
    for force in forces:
        state = exact(state, torch.tensor([[float(force)]], dtype=torch.float64))
        states.append(state[0].numpy())
    return np.array(states)


def force_response(
    model, starts: list[np.ndarray], force: float, steps: int, camera: CameraPoses | None = None
) -> list[dict]:
    """For each start state (at rest): the difference between the poses the model predicts
    under a constant +`force` and −`force` (N) for `steps` steps, against the difference
    between the encodings of the plant's states under the same forces. Per start, for each
    step: `ratio` ‖Δ_model‖ / ‖Δ_plant‖ (1: the right gain) and `cosine` of the two (1: the
    right direction)."""
    camera = camera or CameraPoses(model)
    rows = []
    for start in starts:
        pose = camera(start)
        differences = []
        for sign in (1.0, -1.0):
            forces = np.full(steps, sign * force)
            true = torch.stack([camera(s) for s in plant_states(start, forces)])
            differences.append((rollout_poses(model, pose, pose, forces), true))
        (model_up, true_up), (model_down, true_down) = differences
        predicted, actual = model_up - model_down, true_up - true_down
        rows.append(
            {
                "start": [float(v) for v in start],
                "ratio": (predicted.norm(dim=-1) / actual.norm(dim=-1)).tolist(),
                "cosine": torch.nn.functional.cosine_similarity(predicted, actual, dim=-1).tolist(),
            }
        )
    return rows


def holding_forces(
    model,
    angles_deg: list[float],
    forces: np.ndarray,
    steps: int,
    camera: CameraPoses | None = None,
) -> list[dict]:
    """For each pole angle from upright (at rest, cart at 0): the constant force among
    `forces` (N) under which the model predicts the least pose change over `steps` steps
    (`model_force`), and the one under which the encodings of the plant's states change
    least (`plant_force`). MPPI towards the upright image settles where the model's
    force is zero: a model whose zero sits off upright balances the pole at that tilt,
    pushing the cart ever faster to hold it."""
    camera = camera or CameraPoses(model)
    rows = []
    for degrees in angles_deg:
        start = upright_state() + np.array([0.0, np.deg2rad(degrees), 0.0, 0.0])
        pose = camera(start)
        predicted, actual = [], []
        for force in forces:
            constant = np.full(steps, force)
            predicted.append(float((rollout_poses(model, pose, pose, constant)[-1] - pose).norm()))
            actual.append(float((camera(plant_states(start, constant)[-1]) - pose).norm()))
        rows.append(
            {
                "angle_deg": degrees,
                "model_force": float(forces[int(np.argmin(predicted))]),
                "plant_force": float(forces[int(np.argmin(actual))]),
            }
        )
    return rows


def window_start(time_s: float, num_states: int, horizon: int) -> int:
    """The index of the state at `time_s` (s) of a log of `num_states` states every DT,
    from which a `horizon`-step window fits (it needs the state before it too);
    ValueError if none does."""
    k = int(round(time_s / DT))
    if not 1 <= k <= num_states - horizon - 1:
        raise ValueError(
            f"time {time_s} s: the log holds {num_states} states of {DT} s, too few for "
            f"a {horizon}-step window there"
        )
    return k


def errors_along(
    model,
    states: np.ndarray,
    forces: np.ndarray,
    times: list[float],
    horizon: int,
    camera: CameraPoses | None = None,
) -> list[dict]:
    """Open-loop prediction errors along a logged closed loop: `states` (N, 4) every DT
    and `forces` (N,) (force k applied from state k to k + 1). From each time in `times`
    (s) the model rolls the logged forces out for `horizon` steps from the encodings of
    the two frames there; per step, `relative_error` ‖prediction − encoding‖ over the
    encoded motion since the start ‖encoding − start pose‖ (NaN where the encodings do
    not move: the cart out of view)."""
    camera = camera or CameraPoses(model)
    rows = []
    for time_s in times:
        k = window_start(time_s, len(states), horizon)
        pose = camera(states[k])
        predicted = rollout_poses(model, camera(states[k - 1]), pose, forces[k : k + horizon])
        true = torch.stack([camera(s) for s in states[k + 1 : k + horizon + 1]])
        motion = (true - pose).norm(dim=-1)
        error = (predicted - true).norm(dim=-1)
        relative = torch.where(motion > 1e-6, error / motion, torch.nan)
        rows.append(
            {
                "time_s": time_s,
                "state": [float(v) for v in states[k]],
                "relative_error": relative.tolist(),
            }
        )
    return rows


def logged_loop(path) -> tuple[np.ndarray, np.ndarray]:
    """The true states (N, 4) and forces (N,) of a cart-pole run's MCAP log
    (`cartpole_mppi.py --out`: /cartpole/state and /cartpole/force, every DT)."""
    from diagrams.logs.mcap_reader import LogReader

    log = LogReader(path)
    states = np.array([m["value"] for _, m in log.messages("/cartpole/state")])
    forces = np.array([m["value"][0] for _, m in log.messages("/cartpole/force")])
    return states, forces
