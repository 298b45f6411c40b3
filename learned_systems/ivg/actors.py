"""IVG's actors on Ray (`diagrams.cluster`): each runs episodes of the current policy in its
own tabletop environment and returns them to the learner, which trains on them.

The learner puts its parameters into Ray's object store when an actor starts an episode
and they have changed since the last put, and hands the actor the reference: every
actor's episode begins from the learner's latest parameters, without a copy per update or
per actor. The episodes' tasks and seeds are drawn here, in the learner's process, from a
stream seeded by the run's seed and episode count, so a resumed run does not repeat its
scenes.

Faults: an episode that raises is reported and dropped (`EpisodeLost`); an actor process
that dies is restarted by Ray and its episode dropped; MAX_ACTOR_FAILURES in a row
retire an actor, and the run fails only when every actor is retired.
"""

from __future__ import annotations

import dataclasses as dc
import time

import numpy as np
import torch

from diagrams.cluster import connect
from learned_systems.common.checkpoints import make_agent
from learned_systems.ivg.training import Acting, TrainSpec, make_env, run_episode

MAX_ACTOR_FAILURES = 10
"""Episodes lost in a row after which an actor is given up."""


@dc.dataclass
class EpisodeLost:
    """An episode an actor did not finish: `actor_died` when its process was lost (Ray
    restarts it), else the episode raised `error`."""

    actor: int
    error: str
    actor_died: bool


class EpisodeActor:
    """One actor: a tabletop environment and a copy of the agent (a Ray actor, one CPU)."""

    def __init__(self, index: int, spec: TrainSpec):
        torch.set_num_threads(1)
        self.env = make_env(spec.task, spec.config, spec.episode_steps)
        self.model = make_agent(spec.config)
        self.acting = Acting(self.model, seed=spec.seed * 1000 + index)
        self.version = None

    def episode(self, parameters: dict, version: int, task: int, seed: int) -> dict:
        """Runs one episode with the learner's parameters of `version` (updates)."""
        if version != self.version:
            self.model.load_state_dict(parameters)
            self.version = version
        return {**run_episode(self.env, self.acting, seed=seed, task=task), "version": version}


class RayActors:
    """`spec.actors` EpisodeActors on Ray (a local Ray, or the cluster at
    `spec.ray_address`), each always running one episode for `model`'s learner."""

    RETRY_S = 0.25
    """s between calls to an actor that Ray is restarting."""

    def __init__(self, spec: TrainSpec, model: torch.nn.Module, episodes_done: int):
        import ray

        connect(spec.ray_address, spec.actors)
        remote = ray.remote(num_cpus=1, max_restarts=-1, max_task_retries=0)(EpisodeActor)
        self.actors = [remote.remote(k, spec) for k in range(spec.actors)]
        self.model, self.num_tasks = model, spec.config.num_rewards
        self.rng = np.random.default_rng([spec.seed, episodes_done])
        self.parameters, self.version = None, None
        self.failures = [0] * spec.actors
        self.restarting = [False] * spec.actors
        self.running: dict = {}  # episode future -> actor index
        self.due: dict[int, float] = {}  # actor index -> when to call it again
        for index in range(spec.actors):
            self.start(index, version=0)

    def start(self, index: int, version: int) -> None:
        """Starts actor `index` on a new episode with the parameters of `version`."""
        import ray

        if version != self.version:
            state = {k: v.detach().cpu() for k, v in self.model.state_dict().items()}
            self.parameters, self.version = ray.put(state), version
        task, seed = int(self.rng.integers(self.num_tasks)), int(self.rng.integers(2**31))
        future = self.actors[index].episode.remote(self.parameters, version, task, seed)
        self.running[future] = index

    def finished(self, version: int, timeout: float) -> list[dict | EpisodeLost]:
        """The episodes finished within `timeout` s (at least one if any finishes in
        it, then every one already done), each actor started again at once with the
        parameters of `version` (one that Ray is restarting, every RETRY_S until it is
        back). RuntimeError when every actor is retired."""
        import ray
        from ray.exceptions import ActorUnavailableError, RayActorError, RayTaskError

        now = time.monotonic()
        for index, when in list(self.due.items()):
            if when <= now:
                del self.due[index]
                self.start(index, version)
        if not self.running and not self.due:
            raise RuntimeError(
                f"every actor failed {MAX_ACTOR_FAILURES} episodes in a row; see the warnings above"
            )
        if self.due:
            timeout = min(timeout, max(0.0, min(self.due.values()) - now))
        if not self.running:
            time.sleep(timeout)
            return []
        futures = list(self.running)
        ready, waiting = ray.wait(futures, num_returns=1, timeout=timeout)
        if ready and waiting:
            ready += ray.wait(waiting, num_returns=len(waiting), timeout=0)[0]
        results = []
        for future in ready:
            index = self.running.pop(future)
            try:
                result = ray.get(future)
            except ActorUnavailableError:
                if self.restarting[index]:  # a call made while Ray restarts it: not run
                    self.due[index] = time.monotonic() + self.RETRY_S
                    continue
                self.lose(index, "its process was lost", died=True, results=results)
                continue
            except (RayActorError, RayTaskError) as error:
                died = isinstance(error, RayActorError)
                self.lose(index, str(error).splitlines()[0], died, results)
                continue
            # copies: the arrays Ray returns pin its object store while they live
            data = result["data"]
            result["data"] = {
                k: np.array(v) if isinstance(v, np.ndarray) else v for k, v in data.items()
            }
            results.append({**result, "actor": index})
            self.failures[index], self.restarting[index] = 0, False
            self.start(index, version)
        return results

    def lose(self, index: int, error: str, died: bool, results: list) -> None:
        """Records actor `index`'s lost episode in `results`; calls it again (after
        RETRY_S if it died) unless MAX_ACTOR_FAILURES in a row retire it."""
        results.append(EpisodeLost(index, error, died))
        self.failures[index] += 1
        self.restarting[index] = died
        if self.failures[index] < MAX_ACTOR_FAILURES:
            self.due[index] = time.monotonic() + (self.RETRY_S if died else 0.0)

    def close(self) -> None:
        import ray

        for actor in self.actors:
            ray.kill(actor)
