"""`gymnasium` adapter of the tabletop environment, and its vectorised form across
processes.

    env = TabletopGymEnv("Lift-R")
    env = gymnasium.make("diagrams.tabletop.gym:structdyn/Tabletop-v0", task="Lift-R")
    observation, info = env.reset(seed=0)
    observation, reward, terminated, truncated, info = env.step(env.action_space.sample())

The observation is a dict (see diagrams.tabletop.env): images (6, S, S) uint8, proprio
(17,), features (16 N,) float32; `state_only=True` leaves the images out (and renders
nothing). The reward is the task's own channel; `info["rewards"]` holds all M channels of
a multi-task task and `info["terms"]` every logged term. For a multi-task task,
`reset(options={"task_id": k})` makes channel k the reward and the observation carries
`task_id`.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from diagrams.tabletop.env import FEATURES_PER_OBJECT, TabletopEnv
from diagrams.tabletop.scene import TabletopConfig
from diagrams.tabletop.tasks import PROPRIO_SIZE, get_task

ENV_ID = "structdyn/Tabletop-v0"
"""Registered on import of this module; `gymnasium.make("diagrams.tabletop.gym:" + ENV_ID)`
imports it first. Its spec's `max_episode_steps` is the episode's 200 steps."""


class TabletopGymEnv(gym.Env):
    """A gymnasium.Env over TabletopEnv (see module doc)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(
        self,
        task: str = "Lift-R",
        config: TabletopConfig | None = None,
        state_only: bool = False,
        render_mode: str | None = "default",
    ):
        """`render_mode`: "rgb_array" (the default with cameras) or None (the default and
        the only mode with `state_only`, which renders nothing)."""
        if render_mode == "default":
            render_mode = None if state_only else "rgb_array"
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be 'rgb_array' or None, not {render_mode!r}")
        if render_mode is not None and state_only:
            raise ValueError("render_mode 'rgb_array' needs the cameras, not state_only=True")
        self.render_mode = render_mode
        if state_only:  # this instance has no render mode to offer
            self.metadata = {**self.metadata, "render_modes": []}
        self.env = TabletopEnv(get_task(task), config, cameras=not state_only)
        size = self.env.config.image_size
        channels = len(self.env.task.channels)
        observation = {
            "proprio": spaces.Box(-np.inf, np.inf, (PROPRIO_SIZE,), np.float32),
            "features": spaces.Box(
                -np.inf, np.inf, (FEATURES_PER_OBJECT * len(self.env.task.objects),), np.float32
            ),
        }
        if not state_only:
            observation["images"] = spaces.Box(0, 255, (6, size, size), np.uint8)
        if channels > 1:
            observation["task_id"] = spaces.Discrete(channels)
        self.observation_space = spaces.Dict(observation)
        self.action_space = spaces.Box(-1.0, 1.0, (5,), np.float32)
        self.task_id = 0

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        task_id = (options or {}).get("task_id", 0)
        if not 0 <= task_id < len(self.env.task.channels):
            raise ValueError(
                f"task_id must be in [0, {len(self.env.task.channels)}), not {task_id}"
            )
        self.task_id = task_id
        seed = int(self.np_random.integers(2**31)) if seed is None else seed
        return self._observation(self.env.reset(seed=seed)), {}

    def step(self, action):
        result = self.env.step(action)
        info = {"rewards": result.rewards, "terms": result.terms}
        if result.failure:
            info["failure"] = result.failure
        reward = float(result.rewards[self.task_id])
        return (
            self._observation(result.observation),
            reward,
            result.terminated,
            result.truncated,
            info,
        )

    def render(self):
        """Both camera images side by side, (S, 2S, 3) uint8."""
        if self.render_mode is None:
            return None
        return np.concatenate(list(self.env.render()), axis=1)

    def _observation(self, observation: dict) -> dict:
        if "task_id" in self.observation_space.spaces:
            observation = {**observation, "task_id": self.task_id}
        return observation


def make_vector_env(
    task: str, num_envs: int, state_only: bool = False, config: TabletopConfig | None = None
) -> gym.vector.AsyncVectorEnv:
    """`num_envs` environments, each in its own process (spawned, so that no Drake or GL
    state is shared), stepped in parallel by gymnasium's AsyncVectorEnv."""
    get_task(task)  # a bad name fails here, not in the workers
    return gym.vector.AsyncVectorEnv(
        [lambda: TabletopGymEnv(task, config, state_only) for _ in range(num_envs)],
        context="spawn",
    )


if ENV_ID not in gym.registry:
    gym.register(
        ENV_ID, entry_point=TabletopGymEnv, max_episode_steps=TabletopConfig().episode_steps
    )
