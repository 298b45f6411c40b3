"""The Sawyer tabletop's environment steps per second (`scripts/bench.py`'s tabletop
section)."""

from __future__ import annotations

import time

import numpy as np


def tabletop_rates(steps: int, repeats: int) -> dict[str, list[float]]:
    """Environment steps (50 ms of simulated time each) per wall second on Lift-R, each
    configuration measured `repeats` times, interleaved (these machines drift by ±30%)."""
    from diagrams.tabletop.env import TabletopEnv
    from diagrams.tabletop.gym import make_vector_env
    from diagrams.tabletop.policies import RandomPolicy, ScriptedPolicy

    def single(env, policy) -> float:
        env.reset(seed=0)
        policy.reset()
        start = time.perf_counter()
        for _ in range(steps):
            if env.step(policy(env)).truncated:
                env.reset(seed=1)
        return steps / (time.perf_counter() - start)

    def vector(envs, num_envs: int) -> float:
        envs.reset(seed=0)
        actions = np.random.default_rng(0).uniform(-1, 1, (steps // num_envs, num_envs, 5))
        start = time.perf_counter()
        for action in actions.astype(np.float32):
            envs.step(action)
        return len(actions) * num_envs / (time.perf_counter() - start)

    runs = {}
    for cameras in (False, True):
        env = TabletopEnv("Lift-R", cameras=cameras)
        label = "two 64x64 cameras" if cameras else "no cameras"
        runs[f"random actions, {label}"] = lambda env=env: single(env, RandomPolicy(0))
        runs[f"scripted pick-and-lift, {label}"] = lambda env=env: single(
            env, ScriptedPolicy(env.task)
        )
    envs = make_vector_env("Lift-R", 2)
    envs.reset(seed=0)
    runs["random actions, two cameras, 2 processes"] = lambda: vector(envs, 2)
    rates = {label: [] for label in runs}
    try:
        for _ in range(repeats):
            for label, run in runs.items():
                rates[label].append(run())
    finally:
        envs.close()
    return rates
