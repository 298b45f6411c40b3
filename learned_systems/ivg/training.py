"""The IVG learning system (thesis Alg. 3, 4.5.4), which also runs the SVG(0) and MPO
baselines (`IVGConfig.agent`): actors that run the current policy in tabletop
environments, a replay of H + N step sequences, and a learner.

    run = train(TrainSpec(task="Reach-R", config=preset(PRESETS, "cpu", pixels=False)), "runs/x")

With `actors >= 1` the actors are Ray actors (learned_systems.ivg.actors: a local Ray, or
a cluster's nodes), each starting every episode from the learner's latest parameters and
returning its finished episodes. With `actors = 0` the learner collects episodes itself
between updates (deterministic; used by the tests). The actor encodes the last H
observations afresh at every step, as the learner encodes its histories, so the policy
sees the same kind of latent in both.

A run folder holds config.json, episodes.csv (one row per finished episode: actor,
return, environment steps, wall time, parameter version), metrics.csv (learner losses),
checkpoints/last.pt (model, target, optimisers, counters and, with `actors = 0`, the
random streams) with checkpoints/replay.pt beside it (`resume=True` continues from both,
writing config.resumed_at_<steps>.json; with `actors = 0` exactly where the run stopped,
as if it had not: same updates, same episodes; with actors, whose episodes arrive
as they finish, with the same replay but not the same timing), learning_curves.png
(return against environment steps and wall time; plot_learning_curves draws several runs
in one figure), and eval/ (greedy episodes of the final policy in the tabletop diagram:
eval.csv, results.json, MCAP logs, video.png, predictions.png for pixel agents). With
`eval_every`, also evaluations.csv (greedy evaluations during training),
checkpoints/best.pt (the parameters of the best of them) and eval_best/ (that policy
evaluated as eval/'s).
"""

from __future__ import annotations

import collections
import dataclasses as dc
import json
import math
import time
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from learned_systems.common.checkpoints import (
    AGENT,
    AGENT_VERSION,
    REPLAY,
    REPLAY_VERSION,
    load_agent,
    make_agent,
    read_agent_checkpoint,
    read_tagged,
    save_tagged,
)
from learned_systems.common.devices import module_device, on_device, resolve_device
from learned_systems.common.run_folder import RunFolder, read_csv, write_results
from learned_systems.ivg.model import IVGConfig, IVGModel, losses
from learned_systems.ivg.mpo import MPODuals
from learned_systems.ivg.mpo import losses as mpo_losses

TRANSFERRED = ("encoder.", "transition.", "decoder.")
"""The parts of a trained agent a new task starts from (thesis 4.5.7)."""


@dc.dataclass
class TrainSpec:
    """What to train and for how long."""

    task: str = "Reach-R"
    config: IVGConfig = dc.field(default_factory=IVGConfig)
    actors: int = 1
    """Actors (Ray, learned_systems.ivg.actors); 0 = the learner collects episodes itself."""
    env_steps: int = 100_000
    """Stop after this many environment steps in all..."""
    hours: float = math.inf
    """... or after this many hours of wall time."""
    replay_capacity: int = 100_000
    """Sequences of H + N steps the replay holds."""
    warmup: int = 500
    """No update before the replay holds this many sequences."""
    update_ratio: float = 1.0
    """At most this many learner updates per environment step (0: no limit)."""
    episode_steps: int = 200
    """Control steps of an episode (0.05 s each)."""
    checkpoint_period: float = 120.0
    """Seconds between checkpoints."""
    metrics_period: int = 25
    """Learner updates between rows of metrics.csv."""
    eval_episodes: int = 5
    """Greedy episodes in the tabletop diagram at the end (learned_systems.ivg.system)."""
    eval_every: int = 0
    """Environment steps between greedy evaluations of the policy during training (0:
    none): `eval_episodes` episodes each, seeded from `VALIDATION_SEED` (apart from the
    final evaluation's), logged to evaluations.csv; the parameters of the best one are
    kept as checkpoints/best.pt and evaluated at the end beside the last (eval_best/)."""
    seed: int = 0
    """Seeds the weights, the replay's sampling and the actors' episodes."""
    device: str = "auto"
    """Where the learner runs: auto (CUDA if available), cpu or cuda."""
    ray_address: str | None = None
    """The Ray cluster the actors run on: auto or HOST:PORT; none: a local Ray."""


# ---------------------------------------------------------------------------- replay


class ReplayBuffer:
    """Whole episodes, sampled as uniformly random sequences of `length` consecutive steps;
    the oldest episodes leave while more than `capacity` sequences are held."""

    def __init__(self, capacity: int, length: int, seed: int = 0):
        self.capacity, self.length = capacity, length
        self.episodes: collections.deque[dict] = collections.deque()
        self.num_sequences = 0
        self.rng = np.random.default_rng(seed)

    def _count(self, episode: dict) -> int:
        return max(0, len(episode["actions"]) - self.length + 1)

    def add(self, episode: dict) -> None:
        if self._count(episode) == 0:
            return
        self.episodes.append(episode)
        self.num_sequences += self._count(episode)
        while self.num_sequences > self.capacity and len(self.episodes) > 1:
            self.num_sequences -= self._count(self.episodes.popleft())

    def state(self) -> dict:
        """What `load_state` needs to continue exactly: the episodes and the sampler."""
        return {
            "episodes": list(self.episodes),
            "num_sequences": self.num_sequences,
            "rng": self.rng.bit_generator.state,
        }

    def load_state(self, state: dict) -> None:
        self.episodes = collections.deque(state["episodes"])
        self.num_sequences = state["num_sequences"]
        self.rng.bit_generator.state = state["rng"]

    def sample(self, batch_size: int, device="cpu") -> dict:
        """A batch of sequences as tensors (see learned_systems.ivg.model); images in [0, 1]."""
        counts = np.array([self._count(e) for e in self.episodes])
        picks = self.rng.choice(len(counts), size=batch_size, p=counts / counts.sum())
        starts = [int(self.rng.integers(counts[k])) for k in picks]
        window = [(self.episodes[k], s) for k, s in zip(picks, starts, strict=True)]

        def stack(key):
            return torch.as_tensor(np.stack([e[key][s : s + self.length] for e, s in window]))

        observations = {k: stack(k).float() for k in ("proprio", "features") if k in window[0][0]}
        if "images" in window[0][0]:
            observations["images"] = stack("images").to(device).float() / 255.0
        return {
            "observations": on_device(observations, device),
            "actions": stack("actions").float().to(device),
            "rewards": stack("rewards").float().to(device),
            "behaviour_log_prob": stack("log_prob").float().to(device),
            "task": torch.tensor([e["task"] for e, _ in window], device=device),
        }


# ---------------------------------------------------------------------------- acting


class Acting:
    """The agent's policy at run time: encodes the last H observations (from a zero LSTM
    state, as the learner encodes its histories) and samples (or, `greedy`, takes the
    mean of) the Gaussian policy. Actions to the environment are clipped to [-1, 1]."""

    def __init__(self, model: IVGModel, greedy: bool = False, seed: int = 0):
        self.model, self.greedy = model, greedy
        self.generator = torch.Generator().manual_seed(seed)
        self.embeddings: collections.deque = collections.deque(maxlen=model.config.history)

    def reset(self) -> None:
        self.embeddings.clear()

    @torch.no_grad()
    def __call__(self, observation: dict, task: int = 0) -> tuple[np.ndarray, np.ndarray, float]:
        """(action for the environment, raw sample, its log-probability)."""
        model = self.model
        device = module_device(model)
        tensors = on_device(observation_tensors(observation, model.config), device)
        self.embeddings.append(model.encoder.embed(tensors))
        task_onehot = model.task_onehot(torch.tensor([task], device=device))
        dist = model.policy(model.encoder.window_latent(self.embeddings), task_onehot)
        if self.greedy:
            sample = dist.mean
        else:
            noise = torch.randn(dist.mean.shape, generator=self.generator)
            sample = dist.mean + dist.stddev * noise.to(device)
        log_prob = float(dist.log_prob(sample).sum())
        sample = sample[0].cpu().numpy()
        return np.clip(sample, -1.0, 1.0), sample, log_prob


def observation_tensors(observation: dict, config: IVGConfig) -> dict:
    """One environment observation as a batch of one, as the model reads it."""
    out = {"proprio": torch.as_tensor(observation["proprio"], dtype=torch.float32)[None]}
    if config.pixels:
        out["images"] = torch.as_tensor(observation["images"], dtype=torch.float32)[None] / 255.0
    else:
        out["features"] = torch.as_tensor(observation["features"], dtype=torch.float32)[None]
    return out


def make_env(task: str, config: IVGConfig, episode_steps: int = 200):
    from diagrams.tabletop.env import TabletopEnv
    from diagrams.tabletop.scene import TabletopConfig

    env_config = TabletopConfig(image_size=config.image_size, episode_steps=episode_steps)
    return TabletopEnv(task, env_config, cameras=config.pixels)


def run_episode(env, acting, seed: int, task: int = 0, record=None) -> dict:
    """One episode with `acting` (an Acting, or any behaviour with its reset() and call);
    returns its data (numpy arrays, see ReplayBuffer; images when the environment has
    cameras) and statistics. `record(observation, action, result)` is called at every step
    if given."""
    observation = env.reset(seed=seed)
    acting.reset()
    data = collections.defaultdict(list)
    episode_return, failure = 0.0, None
    while True:
        action, sample, log_prob = acting(observation, task)
        for key in ("proprio", "features", "images"):
            if key in observation:
                data[key].append(observation[key])
        result = env.step(action)
        if record is not None:
            record(observation, action, result)
        data["actions"].append(sample.astype(np.float32))
        data["rewards"].append(result.rewards.astype(np.float32))
        data["log_prob"].append(np.float32(log_prob))
        episode_return += float(result.rewards[task])
        observation = result.observation
        if result.terminated or result.truncated:
            failure = result.failure
            break
    episode = {k: np.stack(v) for k, v in data.items()}
    episode["task"] = task
    return {
        "data": episode,
        "task": task,
        "return": episode_return,
        "steps": len(data["actions"]),
        "failure": failure,
    }


# ---------------------------------------------------------------------------- learning


class Learner:
    """The online and target networks, an Adam optimiser per loss with the parameters it
    trains (IVG: "model", everything but the policy, and "policy"; MPO: "critic", the
    critic and the encoder, "policy", and "duals", its temperature and multipliers), and
    the update counter."""

    def __init__(self, config: IVGConfig, device="cpu"):
        self.config, self.device = config, torch.device(device)
        self.model = make_agent(config).to(self.device)
        self.target = make_agent(config).to(self.device)
        self.target.load_state_dict(self.model.state_dict())
        self.target.requires_grad_(False)
        policy = list(self.model.policy.parameters())
        rate = config.learning_rate
        if config.agent == "mpo":
            self.duals = MPODuals().to(self.device)
            groups = {
                "critic": (self.model.critic_parameters(), rate),
                "policy": (policy, rate),
                "duals": (list(self.duals.parameters()), config.mpo_dual_learning_rate),
            }
        else:
            self.duals = None
            groups = {"model": (self.model.model_parameters(), rate), "policy": (policy, rate)}
        self.parameters = {name: params for name, (params, _) in groups.items()}
        self.optimizers = {
            name: torch.optim.Adam(params, lr) for name, (params, lr) in groups.items()
        }
        self.updates = 0

    def losses(self, batch: dict) -> dict[str, torch.Tensor]:
        if self.duals is not None:
            return mpo_losses(self.model, self.target, self.duals, batch)
        return losses(self.model, self.target, batch)

    def update(self, batch: dict) -> dict[str, float]:
        out = self.losses(batch)
        grads = {
            name: torch.autograd.grad(out[name], params, allow_unused=True)
            for name, params in self.parameters.items()
        }
        for name, params in self.parameters.items():
            for p, g in zip(params, grads[name], strict=True):
                p.grad = g
            torch.nn.utils.clip_grad_norm_(params, 40.0)
            self.optimizers[name].step()
        self.updates += 1
        if self.updates % self.config.target_period == 0:
            self.target.load_state_dict(self.model.state_dict())
        return {k: float(v.detach()) for k, v in out.items()}

    def state(self) -> dict:
        state = {
            "model": self.model.state_dict(),
            "target": self.target.state_dict(),
            "updates": self.updates,
            **{f"{name}_optimizer": o.state_dict() for name, o in self.optimizers.items()},
        }
        if self.duals is not None:
            state["duals"] = self.duals.state_dict()
        return state

    def load_state(self, state: dict) -> None:
        self.model.load_state_dict(state["model"])
        self.target.load_state_dict(state["target"])
        for name, optimizer in self.optimizers.items():
            optimizer.load_state_dict(state[f"{name}_optimizer"])
        if self.duals is not None:
            self.duals.load_state_dict(state["duals"])
        self.updates = state["updates"]

    def transfer_from(self, checkpoint_path: str | Path) -> list[str]:
        """Starts from the encoder, transition and decoder of another run's checkpoint
        (thesis 4.5.7; an MPO agent has only the encoder); returns the names of the copied
        tensors."""
        source = read_agent_checkpoint(checkpoint_path)["learner"]["model"]
        own = self.model.state_dict()
        copied = [k for k in source if k.startswith(TRANSFERRED) and k in own]
        for k in copied:
            if own[k].shape != source[k].shape:
                raise ValueError(
                    f"cannot transfer {k}: shape {tuple(source[k].shape)} != {tuple(own[k].shape)}"
                )
            own[k] = source[k]
        self.model.load_state_dict(own)
        self.target.load_state_dict(own)
        return copied


def save_checkpoint(
    path: Path,
    learner: Learner,
    spec: TrainSpec,
    counters: dict,
    replay: ReplayBuffer | None = None,
    random: dict | None = None,
) -> None:
    """The agent checkpoint at `path` and, with `replay`, the replay beside it
    (`REPLAY_FILE`); `random`: the run's random number generators' states, for an exact
    resume. The replay is written first: a checkpoint never outruns it."""
    if replay is not None:
        state = {"updates": learner.updates, **replay.state()}
        save_tagged(path.parent / REPLAY_FILE, REPLAY, REPLAY_VERSION, state)
    saved = {"config": dc.asdict(spec.config), "task": spec.task, "learner": learner.state()}
    saved.update(counters=counters, random=random)
    save_tagged(path, AGENT, AGENT_VERSION, saved)


REPLAY_FILE = "replay.pt"
"""The replay saved beside a run's checkpoint (same updates count), so a resume continues
with it."""


def load_replay(replay: ReplayBuffer, path: Path, updates: int) -> bool:
    """Fills `replay` from the file saved with a checkpoint of `updates` updates; False
    (replay left empty) when there is none or it belongs to another checkpoint."""
    if not path.is_file():
        return False
    saved = read_tagged(path, REPLAY, REPLAY_VERSION, "IVG replay")
    if saved.get("updates") != updates:
        return False
    replay.load_state(saved)
    return True


EPISODE_FIELDS = [
    "episode",
    "actor",
    "task",
    "return",
    "steps",
    "env_steps",
    "wall_time",
    "version",
    "failure",
]
EVALUATION_FIELDS = ["env_steps", "updates", "wall_time", "mean", "std", "final_reward"]
"""evaluations.csv: a greedy evaluation during training (`TrainSpec.eval_every`): its
returns' mean and standard deviation and its episodes' mean final reward."""
VALIDATION_SEED = 20_000
"""The first seed of the evaluations during training; the final evaluation's episodes
start at evaluate_agent's 10,000, so the best checkpoint is not picked on them."""
METRIC_FIELDS = [
    "updates",
    "env_steps",
    "wall_time",
    "model",
    "policy",
    "proprio",
    "features",
    "image",
    "consistency",
    "reward",
    "value",
    "q",
    "objective",
    "rho",
    "critic",
    "temperature",
    "kl_mean",
    "kl_std",
    "alpha_mean",
    "alpha_std",
    "policy_std",
    "updates_per_s",
]


def train(
    spec: TrainSpec,
    run_dir: str | Path,
    resume: bool = False,
    transfer: str | None = None,
    progress: bool = True,
) -> Path:
    """Trains an IVG agent (see module doc) into `run_dir`; returns the run folder."""
    if spec.eval_every and not spec.eval_episodes:
        raise ValueError("eval_every needs eval_episodes >= 1: an evaluation runs that many")
    folder = RunFolder(run_dir, resume)
    run, checkpoint_path = folder.path, folder.last
    torch.manual_seed(spec.seed)
    learner = Learner(spec.config, resolve_device(spec.device))
    replay = ReplayBuffer(spec.replay_capacity, spec.config.sequence_length, spec.seed)
    counters = {"env_steps": 0, "episodes": 0, "wall_time": 0.0}
    config_name, random = "config.json", None
    if folder.resuming:
        checkpoint = read_agent_checkpoint(checkpoint_path)
        if checkpoint["config"] != dc.asdict(spec.config) or checkpoint["task"] != spec.task:
            raise ValueError(
                f"{run} was trained on {checkpoint['task']} with {checkpoint['config']}; "
                "resume it with the same task and agent configuration"
            )
        learner.load_state(checkpoint["learner"])
        counters, random = checkpoint["counters"], checkpoint.get("random")
        config_name = f"config.resumed_at_{counters['env_steps']}.json"
        if not load_replay(replay, checkpoint_path.parent / REPLAY_FILE, learner.updates):
            tqdm.write(f"warning: {run} has no replay saved with its checkpoint: it restarts empty")
    elif transfer:
        copied = learner.transfer_from(transfer)
        counters["transferred"] = len(copied)
    folder.write_config(
        {"spec": dc.asdict(spec), "resumed_at": counters, "transfer": transfer}, config_name
    )
    done = counters["env_steps"]
    episodes_log = folder.log("episodes.csv", EPISODE_FIELDS, "env_steps", done)
    metrics_log = folder.log("metrics.csv", METRIC_FIELDS, "env_steps", done)
    evaluations_log = None
    if spec.eval_every:
        evaluations_log = folder.log("evaluations.csv", EVALUATION_FIELDS, "env_steps", done)
    best_path = checkpoint_path.parent / "best.pt"
    start = time.monotonic() - counters["wall_time"]
    bar = tqdm(
        total=spec.env_steps,
        initial=counters["env_steps"],
        unit="step",
        desc="env steps",
        disable=not progress,
    )

    def lost(episode) -> None:
        """An actor's episode that did not finish (learned_systems.ivg.actors.EpisodeLost)."""
        key = "actor_restarts" if episode.actor_died else "actor_errors"
        counters[key] = counters.get(key, 0) + 1
        tqdm.write(f"warning: actor {episode.actor}'s episode lost: {episode.error}")

    def receive(result: dict) -> None:
        replay.add(result["data"])
        counters["env_steps"] += result["steps"]
        counters["episodes"] += 1
        counters["wall_time"] = time.monotonic() - start
        episodes_log.write(
            {
                **result,
                "episode": counters["episodes"],
                "env_steps": counters["env_steps"],
                "wall_time": round(counters["wall_time"], 2),
            }
        )
        bar.update(result["steps"])
        bar.set_postfix(ret=f"{result['return']:.1f}", updates=learner.updates)
        steps, every = counters["env_steps"], spec.eval_every
        if every and (steps - result["steps"]) // every < steps // every:  # crossed a multiple
            evaluate_during_training()

    def evaluate_during_training() -> None:
        """A greedy evaluation of the current policy (`TrainSpec.eval_every`), logged; its
        parameters kept as best.pt when its mean return is the best so far."""
        from learned_systems.ivg.system import evaluate_agent

        summary = evaluate_agent(
            learner.model,
            spec.task,
            spec.eval_episodes,
            VALIDATION_SEED,
            video=False,
            episode_steps=spec.episode_steps,
            progress=False,
            device=learner.device,
        )
        counters["wall_time"] = time.monotonic() - start
        evaluations_log.write(
            {
                "env_steps": counters["env_steps"],
                "updates": learner.updates,
                "wall_time": round(counters["wall_time"], 2),
                "mean": summary["mean"],
                "std": summary["std"],
                "final_reward": float(np.mean(summary["final_rewards"])),
            }
        )
        tqdm.write(f"evaluation at {counters['env_steps']} steps: return {summary['mean']:.1f}")
        if summary["mean"] > counters.get("best_eval", -math.inf):
            counters["best_eval"] = summary["mean"]
            save_checkpoint(best_path, learner, spec, counters)

    def may_update() -> bool:
        ratio_ok = (
            not spec.update_ratio or learner.updates < spec.update_ratio * counters["env_steps"]
        )
        return replay.num_sequences >= spec.warmup and ratio_ok

    def timed_out() -> bool:
        return time.monotonic() - start >= spec.hours * 3600

    def done() -> bool:
        return counters["env_steps"] >= spec.env_steps or timed_out()

    acting = rng = None  # the learner's own acting (actors = 0), whose states a resume needs

    def checkpoint() -> None:
        counters["wall_time"] = time.monotonic() - start
        states = None
        if acting is not None:
            states = {
                "torch": torch.get_rng_state(),
                "loop": rng.bit_generator.state,
                "acting": acting.generator.get_state(),
            }
        save_checkpoint(checkpoint_path, learner, spec, counters, replay, states)

    last_checkpoint, window = time.monotonic(), (time.monotonic(), learner.updates)

    def learn_step() -> None:
        nonlocal last_checkpoint, window
        out = learner.update(replay.sample(spec.config.batch_size, learner.device))
        if learner.updates % spec.metrics_period == 0:
            now = time.monotonic()
            rate = (learner.updates - window[1]) / max(now - window[0], 1e-9)
            window = (now, learner.updates)
            metrics_log.write(
                {
                    **out,
                    "updates": learner.updates,
                    "env_steps": counters["env_steps"],
                    "wall_time": round(now - start, 2),
                    "updates_per_s": round(rate, 3),
                }
            )
        if time.monotonic() - last_checkpoint > spec.checkpoint_period:
            checkpoint()
            last_checkpoint = time.monotonic()

    if spec.actors == 0:
        acting = Acting(learner.model, seed=spec.seed)
        rng = np.random.default_rng(spec.seed)
        if random is not None:  # continue every stream where the checkpoint left it
            torch.set_rng_state(random["torch"])
            rng.bit_generator.state = random["loop"]
            acting.generator.set_state(random["acting"])
        env = make_env(spec.task, spec.config, spec.episode_steps)
        while True:
            # the updates an episode allows come first, so that a run stopped after an
            # episode and resumed makes the same updates as one that went on
            while may_update() and not timed_out():
                learn_step()
            if done():
                break
            task = int(rng.integers(spec.config.num_rewards))
            result = run_episode(env, acting, seed=int(rng.integers(2**31)), task=task)
            receive({**result, "actor": 0, "version": learner.updates})
    else:
        from learned_systems.ivg.actors import EpisodeLost, RayActors

        actors = RayActors(spec, learner.model, counters["episodes"])
        try:
            while not done():
                timeout = 0.0 if may_update() else 1.0
                for result in actors.finished(learner.updates, timeout):
                    if done():  # finished past the budget: dropped, as those still running
                        break
                    if isinstance(result, EpisodeLost):
                        lost(result)
                    else:
                        receive(result)
                if may_update():
                    learn_step()
        finally:
            actors.close()
    bar.close()
    counters["updates"] = learner.updates
    checkpoint()
    plot_learning_curves([run], run / "learning_curves.png")
    if spec.eval_episodes:
        from learned_systems.ivg.system import evaluate_agent

        evaluated = [(learner.model, run / "eval")]
        if spec.eval_every and best_path.is_file():
            evaluated.append((load_agent(best_path)[0].to(learner.device), run / "eval_best"))
        for model, out in evaluated:
            summary = evaluate_agent(
                model,
                spec.task,
                spec.eval_episodes,
                out=out,
                episode_steps=spec.episode_steps,
                progress=progress,
                device=learner.device,
            )
            write_results(out, summary)
    return run


def run_label(run: Path) -> str:
    """ "IVG(N) Task (state)", "SVG(0) ...", "MPO ..." from a run's config.json."""
    spec = json.loads((run / "config.json").read_text())["spec"]
    horizon = spec["config"]["policy_horizon"]
    name = f"IVG({horizon})" if horizon else "SVG(0)"
    if spec["config"].get("agent") == "mpo":
        name = "MPO"
    observations = "pixels" if spec["config"]["pixels"] else "state"
    return f"{name} {spec['task']} ({observations})"


def plot_learning_curves(
    runs: list[Path], path: Path, smooth: int = 20, labels: list[str] | None = None
) -> Path:
    """Episode return against environment steps and against wall time for each run (its
    episodes as dots, a running mean over `smooth` episodes as a line, and its greedy
    evaluations during training, evaluations.csv, as circles joined by a dashed line),
    each named by its `labels` entry (default: `run_label`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def column(table: list[dict], key: str) -> np.ndarray:
        """Environment steps, or wall time in minutes."""
        x = np.array([float(r[key]) for r in table])
        return x / 60.0 if key == "wall_time" else x

    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8), sharey=True)
    for k, run in enumerate(runs):
        rows = read_csv(run / "episodes.csv")
        if not rows:
            continue
        label = labels[k] if labels else run_label(run)
        evaluations_file = run / "evaluations.csv"
        evaluations = read_csv(evaluations_file) if evaluations_file.is_file() else []
        returns = np.array([float(r["return"]) for r in rows])
        window = min(smooth, len(returns))
        mean = np.convolve(returns, np.ones(window) / window, mode="valid")
        for ax, key in ((axes[0], "env_steps"), (axes[1], "wall_time")):
            x = column(rows, key)
            ax.plot(x, returns, ".", alpha=0.2, color=f"C{k}")
            ax.plot(x[len(x) - len(mean) :], mean, color=f"C{k}", label=label)
            if evaluations:
                greedy = [float(r["mean"]) for r in evaluations]
                ax.plot(
                    column(evaluations, key),
                    greedy,
                    "o--",
                    color=f"C{k}",
                    mec="k",
                    label=f"{label}, greedy",
                )
    axes[0].set(xlabel="environment steps", ylabel="episode return")
    axes[1].set(xlabel="wall time (min)")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path
