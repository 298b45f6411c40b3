"""A trained IVG policy as a Drake LeafSystem, and the tabletop environment it drives.

    env = policy_env(model, "Lift-R")   # TabletopEnv with the policy in its diagram
    observation = env.reset(seed=0)
    result = env.step()                  # the policy acts; env.last_action is its action

IVGPolicySystem (inputs proprio (17) and features (F) for a state agent, or proprio and
images (6 S S, flattened, 0-255) for a pixel agent; output action (5)) runs the network
once per control period in a periodic discrete update at offset 0, under no_grad and in
eval mode. Its discrete state holds the embeddings of the last H - 1 observations (and
how many are valid) and the action: each update encodes the last H observations from a
zero LSTM state, as the learner and the actors do (learned_systems.ivg.training.Acting),
and stores the policy's mean action (or, `sample`, a draw from its Gaussian, as the
training episodes act) clipped to [-1, 1]; the output reads that state.

`evaluate_agent` runs greedy (or sampled) episodes this way and writes their returns, MCAP
logs, a video strip and (pixel agents) the model's open-loop predictions.
"""

from __future__ import annotations

import csv
import time
from pathlib import Path

import numpy as np
import torch
from pydrake.systems.framework import LeafSystem
from tqdm import tqdm

from learned_systems.common.devices import module_device, on_device
from learned_systems.flow.networks import for_inference
from learned_systems.ivg.model import ACTION_SIZE, PROPRIO_SIZE, IVGModel


class IVGPolicySystem(LeafSystem):
    """The greedy (mean) action of an IVG (or MPO) policy (see module doc), run as a copy
    made for inference (`networks.for_inference`); `task` picks the channel of a
    multi-task agent. With `sample` the action is the mean plus the policy's standard
    deviation times a standard normal draw from the system's own generator (`seed` it
    before an episode), as `Acting` draws it for the training episodes."""

    def __init__(
        self,
        model: IVGModel,
        period: float = 0.05,
        task: int = 0,
        device="cpu",
        sample: bool = False,
    ):
        super().__init__()
        c = model.config
        self.device = torch.device(device)
        self.sample = sample
        self.generator = torch.Generator()
        self.model = for_inference(model, self.device)
        self.history = c.history
        self.task = model.task_onehot(torch.tensor([task], device=self.device))
        self._proprio = self.DeclareVectorInputPort("proprio", PROPRIO_SIZE)
        if c.pixels:
            self._images = self.DeclareVectorInputPort("images", 6 * c.image_size**2)
            self._image_shape = (1, 6, c.image_size, c.image_size)
        else:
            self._features = self.DeclareVectorInputPort("features", c.feature_size)
        self._embedding_size = model.encoder.embedding_size
        self._embeddings = self.DeclareDiscreteState(
            max(self.history - 1, 1) * self._embedding_size
        )
        self._valid = self.DeclareDiscreteState(1)
        self._action = self.DeclareDiscreteState(ACTION_SIZE)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("action", self._action)

    def seed(self, seed: int) -> None:
        """Restarts the sampled actions' noise (with `sample`) from `seed`."""
        self.generator.manual_seed(seed)

    def _tensor(self, x) -> torch.Tensor:
        return torch.as_tensor(np.asarray(x), dtype=torch.float32, device=self.device)[None]

    def _observation(self, context) -> dict:
        out = {"proprio": self._tensor(self._proprio.Eval(context))}
        if self.model.config.pixels:
            images = self._tensor(self._images.Eval(context)).reshape(self._image_shape)
            out["images"] = images / 255.0
        else:
            out["features"] = self._tensor(self._features.Eval(context))
        return out

    @torch.no_grad()
    def _update(self, context, discrete_state):
        encoder = self.model.encoder
        current = encoder.embed(self._observation(context))
        stored = np.array(context.get_discrete_state(self._embeddings).get_value())
        stored = torch.as_tensor(stored, dtype=torch.float32, device=self.device)
        stored = stored.reshape(-1, self._embedding_size)
        valid = int(context.get_discrete_state(self._valid).get_value()[0])
        past = stored[stored.shape[0] - valid :] if valid else stored[:0]
        window = [*past[:, None], current]
        dist = self.model.policy(encoder.window_latent(window), self.task)
        action = dist.mean
        if self.sample:
            noise = torch.randn(dist.mean.shape, generator=self.generator)
            action = action + dist.stddev * noise.to(self.device)
        action = action[0].cpu().numpy()
        if self.history > 1:
            kept = torch.cat([stored, current])[1:]
            discrete_state.set_value(self._embeddings, kept.reshape(-1).cpu().numpy())
            discrete_state.set_value(self._valid, [min(valid + 1, self.history - 1)])
        discrete_state.set_value(self._action, np.clip(action, -1.0, 1.0))


def policy_env(
    model: IVGModel,
    task: str,
    meshcat=None,
    task_id: int = 0,
    cameras: bool | None = None,
    device: str | torch.device = "cpu",
    sample: bool = False,
    **config,
):
    """A TabletopEnv of `task` whose diagram holds `model`'s policy (IVGPolicySystem, on
    `device`, greedy or `sample`d), with cameras at the agent's image size if it needs them
    (or if `cameras`); `config` overrides TabletopConfig fields."""
    from diagrams.tabletop.env import TabletopEnv
    from diagrams.tabletop.scene import TabletopConfig

    env_config = TabletopConfig(image_size=model.config.image_size, **config)
    system = IVGPolicySystem(model, env_config.control_period, task_id, device, sample)
    system.set_name("ivg_policy")
    return TabletopEnv(
        task,
        env_config,
        cameras=model.config.pixels if cameras is None else cameras,
        meshcat=meshcat,
        controller=system,
    )


def evaluate_agent(
    model: IVGModel,
    task: str,
    episodes: int = 5,
    seed: int = 10_000,
    out: str | Path | None = None,
    task_id: int = 0,
    video: bool = True,
    meshcat=None,
    realtime: float = 0.0,
    episode_steps: int = 200,
    progress: bool = True,
    device: str | torch.device = "cpu",
    sample: bool = False,
) -> dict:
    """Greedy episodes of `model`'s policy (run on `device`) in the tabletop diagram
    (episode i seeded seed + i; with `sample`, the policy's Gaussian sampled, its noise
    seeded seed + i too). Returns the returns, the final rewards, and the returns' mean
    and std; with `out`, writes there eval.csv (per episode: seed, steps, return, final
    reward, failure), the MCAP log of every episode (cameras, proprioception, actions,
    reward terms), video.png (both cameras every 2 s of the first episode) and, for a
    pixel agent, predictions.png (the first episode's frames against the model's
    open-loop predictions)."""
    from diagrams.tabletop.env import EpisodeRecorder

    env = policy_env(
        model,
        task,
        meshcat,
        task_id,
        cameras=video or model.config.pixels,
        device=device,
        sample=sample,
        episode_steps=episode_steps,
    )
    out = Path(out) if out is not None else None
    recorder = None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        recorder = EpisodeRecorder(out / f"{task}.mcap", env)
    rows, frames, first, first_actions = [], [], [], []
    try:
        for i in tqdm(range(episodes), desc="evaluation", unit="ep", disable=not progress):
            observation = env.reset(seed=seed + i)
            env.controller.seed(seed + i)
            if recorder is not None:
                recorder.begin_episode()
                recorder.record(observation, None, None)
            total, start = 0.0, time.perf_counter()
            while True:
                if i == 0:
                    first.append(observation)
                    if "images" in observation and env.steps % 40 == 0:
                        frames.append(observation["images"])
                result = env.step()
                if i == 0:
                    first_actions.append(np.array(env.last_action, np.float32))
                if recorder is not None:
                    recorder.record(result.observation, env.last_action, result)
                total += float(result.rewards[task_id])
                observation = result.observation
                if realtime > 0:
                    lag = env.context.get_time() / realtime - (time.perf_counter() - start)
                    time.sleep(max(lag, 0.0))
                if result.terminated or result.truncated:
                    break
            rows.append(
                {
                    "seed": seed + i,
                    "steps": env.steps,
                    "return": total,
                    "final_reward": float(result.rewards[task_id]),
                    "failure": result.failure or "",
                }
            )
    finally:
        if recorder is not None:
            recorder.close()
    returns = np.array([r["return"] for r in rows])
    summary = {
        "task": task,
        "returns": returns.tolist(),
        "final_rewards": [r["final_reward"] for r in rows],
        "mean": float(returns.mean()),
        "std": float(returns.std()),
    }
    if out is not None:
        with open(out / "eval.csv", "w", newline="") as f:
            writer = csv.DictWriter(f, list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
        if frames:
            save_video_strip(frames, out / "video.png")
        if model.config.pixels and model.config.agent == "ivg":  # MPO has no model
            save_predictions(model, first, first_actions, out / "predictions.png")
    return summary


def save_video_strip(frames: list[np.ndarray], path: Path, scale: int = 3) -> None:
    """Frames (6, S, S) as rows of left | right camera images, one PNG, each pixel drawn
    `scale` x `scale`."""
    import matplotlib.pyplot as plt

    rows = [
        np.concatenate([np.moveaxis(f[:3], 0, -1), np.moveaxis(f[3:], 0, -1)], 1) for f in frames
    ]
    strip = np.concatenate(rows, 0).repeat(scale, 0).repeat(scale, 1)
    plt.imsave(path, strip)


def save_predictions(model: IVGModel, observations: list[dict], actions: list, path: Path) -> None:
    """Top row the camera frames o^1..o^{H+N}, bottom row the model's: reconstructions of
    the encoder's latents for the H context frames, then the open-loop predictions from
    the true actions."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    c = model.config
    length = min(c.sequence_length, len(actions))

    device = module_device(model)

    def stacked(key):
        return torch.as_tensor(np.stack([o[key] for o in observations[:length]]))[None]

    obs = {"images": stacked("images").float() / 255.0, "proprio": stacked("proprio")}
    with torch.no_grad():
        latents, _ = model.encoder(on_device(obs, device))
        h = latents[:, c.history - 1]
        imagined = [h]
        for t in range(c.history - 1, length - 1):
            h = model.transition(h, torch.as_tensor(actions[t], device=device)[None])
            imagined.append(h)
        sequence = torch.cat([latents[:, : c.history - 1], torch.stack(imagined, 1)], 1)
        images = torch.sigmoid(model.decoder.image(sequence))[0].cpu()
    fig, axes = plt.subplots(2, length, figsize=(2.0 * length, 2.4), squeeze=False)
    for t in range(length):
        for row, frame in enumerate((obs["images"][0, t], images[t])):
            axes[row, t].imshow(np.moveaxis(frame[:3].numpy(), 0, -1))
            axes[row, t].axis("off")
        axes[1, t].set_title(f"{'context' if t < c.history else 'imagined'} t={t + 1}", fontsize=7)
    axes[0, 0].set_title("camera (left)", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
