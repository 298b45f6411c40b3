"""IVG learner updates and actor steps per second (`scripts/bench.py`'s ivg section)."""

from __future__ import annotations

import csv
import tempfile
import time
from pathlib import Path

import numpy as np

from learned_systems.common.presets import preset
from learned_systems.common.timing import calls_per_second


def ivg_rates(repeats: int, steps: int) -> tuple[dict[str, float], dict[str, float]]:
    """IVG learner updates per second (H = 3, N = 5, random batches: the time does not
    depend on the data) for the paper and cpu configurations and the steps between them,
    and actor environment steps per second (policy + environment) against the
    environment alone with random actions."""
    from learned_systems.ivg.model import PRESETS, random_batch
    from learned_systems.ivg.training import Acting, Learner, make_env

    variants = {
        "paper (64x64, widths 32-64, B 32, 6 frames decoded)": preset(PRESETS, "paper"),
        "paper, 2 frames decoded": preset(PRESETS, "paper", decoded_frames=2),
        "paper, 32x32 images": preset(PRESETS, "paper", image_size=32),
        "paper, cpu widths": preset(
            PRESETS, "cpu", image_size=64, decoded_frames=None, batch_size=32
        ),
        "cpu (32x32, cpu widths, B 16, 2 frames)": preset(PRESETS, "cpu"),
        "cpu, state features (no images)": preset(PRESETS, "cpu", pixels=False),
    }
    updates = {}
    for label, config in variants.items():
        learner = Learner(config)
        batch = random_batch(config, batch=config.batch_size)
        updates[label] = calls_per_second(lambda agent=learner, b=batch: agent.update(b), repeats)
    actors = {}
    for label, config in (
        ("state agent (cpu), no cameras", preset(PRESETS, "cpu", pixels=False)),
        ("pixel agent (cpu), two 32x32 cameras", preset(PRESETS, "cpu")),
    ):
        env = make_env("Lift-R", config)
        acting = Acting(Learner(config).model)
        rng = np.random.default_rng(0)
        for name, act in (
            ("environment alone", lambda o, rng=rng: rng.uniform(-1, 1, 5)),
            ("with the policy", lambda o, acting=acting: acting(o)[0]),
        ):
            observation = env.reset(seed=0)
            start = time.perf_counter()
            for _ in range(steps):
                result = env.step(act(observation))
                observation = result.observation
                if result.truncated:
                    observation = env.reset(seed=1)
            actors[f"{label}: {name}"] = steps / (time.perf_counter() - start)
    return updates, actors


def collection_rates(steps: int, actor_counts=(0, 1, 2)) -> dict[int, float]:
    """Environment steps per second that the training loop collects (Lift-R, the cpu state
    agent, no updates: the learner only receives) with each number of actors: 0, the
    learner's own episodes, else Ray actors (Ray started before, so its start-up is not
    counted). The rate is the steady one, between the arrival of the episode a quarter
    of the way through and the last (episodes.csv): a fresh actor process's first
    episodes run slower while it warms up."""
    from diagrams.cluster import connect
    from learned_systems.ivg.model import PRESETS
    from learned_systems.ivg.training import TrainSpec, train

    connect(None, max(actor_counts))
    config = preset(PRESETS, "cpu", pixels=False)
    rates = {}
    for actors in actor_counts:
        spec = TrainSpec(
            task="Lift-R",
            config=config,
            actors=actors,
            env_steps=steps,
            warmup=10**9,
            eval_episodes=0,
        )
        with tempfile.TemporaryDirectory() as out:
            run = train(spec, Path(out) / "run", progress=False)
            episodes = list(csv.DictReader(open(run / "episodes.csv")))
        first, last = episodes[len(episodes) // 4], episodes[-1]
        collected = int(last["env_steps"]) - int(first["env_steps"])
        rates[actors] = collected / (float(last["wall_time"]) - float(first["wall_time"]))
    return rates
