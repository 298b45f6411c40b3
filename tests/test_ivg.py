"""Imagined Value Gradients: V-trace, the value-gradient objective, the model and policy
losses, replay, actors and learner, checkpoints, and the policy as a LeafSystem."""

from __future__ import annotations

import csv
import dataclasses as dc
import json
import subprocess
import sys

import numpy as np
import pytest
import torch

from learned_systems.common.checkpoints import load_agent, read_agent_checkpoint
from learned_systems.common.presets import preset
from learned_systems.common.run_folder import RunFolderError
from learned_systems.ivg.model import (
    PRESETS,
    IVGModel,
    imagined_value,
    kl_penalty,
    losses,
    pool_images,
    prediction_errors,
    random_batch,
    vtrace_targets,
)
from learned_systems.ivg.training import (
    VALIDATION_SEED,
    Acting,
    Learner,
    ReplayBuffer,
    TrainSpec,
    save_checkpoint,
    train,
)

TINY = dict(
    pixels=False,
    proprio_hidden=16,
    encoder_hidden=16,
    latent_size=8,
    transition_hidden=16,
    decoder_hidden=16,
    head_hidden=16,
    policy_hidden=16,
    batch_size=4,
)


def tiny_config(**overrides):
    return preset(PRESETS, "cpu", **{**TINY, **overrides})


def t(values):
    return torch.tensor([values], dtype=torch.float64)


# ---------------------------------------------------------------------------- V-trace


def test_vtrace_on_policy_is_the_n_step_return():
    # gamma = 0.5, r = (1, 2, 3), bootstrap 4: v2 = 3 + 2 = 5, v1 = 2 + 2.5, v0 = 1 + 2.25.
    targets = vtrace_targets(
        t([10.0, 20.0, 30.0]), torch.tensor([4.0]), t([1, 2, 3]), t([1, 1, 1]), 0.5
    )
    assert torch.allclose(targets, t([3.25, 4.5, 5.0]))


def test_vtrace_off_policy_by_hand():
    # delta1 = 1 (2 + 0.5 * 4 - 20) = -16 -> v1 = 4; delta0 = 0.5 (1 + 10 - 10) = 0.5 ->
    # v0 = 10 + 0.5 + 0.5 * 0.5 * (-16) = 6.5.
    targets = vtrace_targets(t([10.0, 20.0]), torch.tensor([4.0]), t([1, 2]), t([0.5, 1.0]), 0.5)
    assert torch.allclose(targets, t([6.5, 4.0]))
    # With every weight 0 the targets are the values themselves.
    values = t([1.0, -2.0, 3.0])
    assert torch.equal(
        vtrace_targets(values, torch.tensor([9.0]), t([5, 5, 5]), t([0, 0, 0]), 0.9), values
    )


# ---------------------------------------------------------------------------- value gradient


class LinearPolicy(torch.nn.Module):
    """a = k h + sigma eps."""

    def __init__(self, gain: float, sigma: float):
        super().__init__()
        self.gain = torch.nn.Parameter(torch.tensor(gain, dtype=torch.float64))
        self.sigma = sigma

    def forward(self, h, task=None):
        return torch.distributions.Normal(self.gain * h, torch.full_like(h, self.sigma))


def test_value_gradient_matches_the_linear_quadratic_closed_form():
    # h' = A h + B a, r = -q h^2 - r a^2, V = -p h^2, a = k h (no noise, no KL), N = 2.
    A, B, q, r, p, gamma, k, h0 = 0.9, 0.5, 1.0, 0.1, 2.0, 0.95, -0.3, 1.5
    policy = LinearPolicy(k, 1.0)
    objective = imagined_value(
        torch.tensor([[h0]], dtype=torch.float64),
        None,
        policy,
        lambda h, a: A * h + B * a,
        lambda h, a: (-q * h**2 - r * a**2)[:, 0],
        lambda h: (-p * h**2)[:, 0],
        horizon=2,
        discount=gamma,
        kl_weight=0.0,
        noise=torch.zeros(2, 1, 1, dtype=torch.float64),
    )
    m = A + B * k
    c = q + r * k**2
    v1 = -c * h0**2 - gamma * p * m**2 * h0**2
    v2 = -c * h0**2 - gamma * c * m**2 * h0**2 - gamma**2 * p * m**4 * h0**2
    assert objective.item() == pytest.approx((v1 + v2) / 2, rel=1e-12)
    (grad,) = torch.autograd.grad(objective.sum(), policy.gain)
    dv1 = -2 * r * k * h0**2 - 2 * gamma * p * m * B * h0**2
    dv2 = (
        -2 * r * k * h0**2
        - gamma * (2 * r * k * m**2 + c * 2 * m * B) * h0**2
        - gamma**2 * p * 4 * m**3 * B * h0**2
    )
    assert grad.item() == pytest.approx((dv1 + dv2) / 2, rel=1e-10)


def test_value_with_noise_and_kl_equals_its_definition():
    # N = 1: V_1 = r(h, a) - lambda (log N(a; k h, s) - log N(a; 0, 1)) + gamma V(h').
    h0, k, sigma, eps, lam, gamma = 0.7, 0.4, 0.3, 1.2, 0.01, 0.9
    policy = LinearPolicy(k, sigma)
    value = imagined_value(
        torch.tensor([[h0]], dtype=torch.float64),
        None,
        policy,
        lambda h, a: h + a,
        lambda h, a: -(a**2)[:, 0],
        lambda h: h[:, 0],
        horizon=1,
        discount=gamma,
        kl_weight=lam,
        noise=torch.tensor([[[eps]]], dtype=torch.float64),
    )
    a = k * h0 + sigma * eps
    log_pi = -0.5 * eps**2 - np.log(sigma) - 0.5 * np.log(2 * np.pi)
    log_prior = -0.5 * a**2 - 0.5 * np.log(2 * np.pi)
    assert value.item() == pytest.approx(-(a**2) - lam * (log_pi - log_prior) + gamma * (h0 + a))


def test_kl_penalty_averages_to_the_analytic_kl():
    dist = torch.distributions.Normal(torch.full((200_000, 2), 0.5), torch.full((200_000, 2), 0.8))
    prior = torch.distributions.Normal(torch.zeros(2), torch.ones(2))
    analytic = torch.distributions.kl_divergence(dist, prior).sum(-1)[0]
    assert kl_penalty(dist, dist.sample()).mean().item() == pytest.approx(analytic.item(), abs=0.01)


# ---------------------------------------------------------------------------- model


@pytest.mark.parametrize(
    "overrides",
    [{}, {"policy_horizon": 0}, {"num_rewards": 3}, {"pixels": True, "image_size": 16}],
    ids=["ivg5", "svg0", "multitask", "pixels"],
)
def test_losses_are_finite_and_reach_their_parameters(overrides):
    config = tiny_config(**overrides)
    model, target = IVGModel(config), IVGModel(config)
    out = losses(model, target, random_batch(config))
    assert torch.isfinite(out["model"]) and torch.isfinite(out["policy"])
    grads = torch.autograd.grad(out["policy"], list(model.policy.parameters()))
    assert all(torch.isfinite(g).all() for g in grads) and any(g.abs().sum() > 0 for g in grads)
    named = dict(model.named_parameters())
    model_grads = torch.autograd.grad(out["model"], model.model_parameters(), allow_unused=True)
    for (name, _), grad in zip(
        [(n, p) for n, p in named.items() if not n.startswith("policy.")], model_grads, strict=True
    ):
        if name.startswith(("encoder", "transition", "reward", "value")):
            assert grad is not None, name
    if config.pixels:
        assert out["image"] > 0
    # the policy's last layer starts near zero: std softplus(0.5413) + min_std = 1.01
    assert float(out["policy_std"]) == pytest.approx(1.0 + config.min_std, abs=0.01)


@pytest.mark.slow
def test_the_learner_fits_a_tiny_fixed_data_set():
    config = tiny_config(learning_rate=3e-3, latent_size=16, encoder_hidden=32, decoder_hidden=32)
    torch.manual_seed(0)
    learner = Learner(config)
    batch = random_batch(config)
    first = learner.update(batch)
    for _ in range(300):
        last = learner.update(batch)
    for part in ("proprio", "features", "reward"):
        assert last[part] < 0.1 * first[part], (part, first[part], last[part])
    assert learner.updates == 301


@pytest.mark.slow
def test_the_policy_objective_improves_with_a_fixed_model():
    # The policy ascends its objective; its optimiser moves only the policy.
    config = tiny_config(learning_rate=3e-3)
    torch.manual_seed(1)
    learner = Learner(config)
    batch = random_batch(config)
    before = {
        n: p.clone() for n, p in learner.model.named_parameters() if not n.startswith("policy.")
    }
    learner.optimizers["model"].step = lambda: None  # freeze the model
    objectives = [learner.update(batch)["objective"] for _ in range(200)]
    assert np.mean(objectives[-20:]) > np.mean(objectives[:20])
    for name, param in learner.model.named_parameters():
        if name in before:
            assert torch.equal(param, before[name]), name


# ---------------------------------------------------------------------------- replay, acting


def fake_episode(index: int, steps: int = 10) -> dict:
    return {
        "proprio": np.zeros((steps, 17), np.float32),
        "features": np.zeros((steps, 32), np.float32),
        "actions": np.stack([np.full(5, 1000 * index + s, np.float32) for s in range(steps)]),
        "rewards": np.zeros((steps, 1), np.float32),
        "log_prob": np.zeros(steps, np.float32),
        "task": 0,
    }


def test_replay_samples_whole_sequences_and_evicts_the_oldest():
    replay = ReplayBuffer(capacity=15, length=4, seed=0)
    for k in range(4):
        replay.add(fake_episode(k))  # 7 sequences each
    assert replay.num_sequences == 14 and len(replay.episodes) == 2  # episodes 2 and 3 kept
    actions = replay.sample(64)["actions"][..., 0]
    assert torch.all(actions[:, 1:] - actions[:, :-1] == 1)  # consecutive steps
    assert set((actions[:, 0] // 1000).int().tolist()) == {2, 3}
    replay.add(fake_episode(9, steps=3))  # shorter than a sequence: ignored
    assert replay.num_sequences == 14


def test_acting_encodes_the_last_h_observations():
    config = tiny_config()
    model = IVGModel(config)
    acting = Acting(model, greedy=True)
    observations = [
        {
            "proprio": np.random.rand(17).astype(np.float32),
            "features": np.random.rand(32).astype(np.float32),
        }
        for _ in range(5)
    ]
    for o in observations:
        action, sample, _ = acting(o)
    window = {
        k: torch.as_tensor(np.stack([o[k] for o in observations[-config.history :]]))[None]
        for k in ("proprio", "features")
    }
    latents, _ = model.encoder(window)
    expected = model.policy(latents[:, -1]).mean[0].detach().numpy()
    np.testing.assert_allclose(sample, expected, atol=1e-6)
    np.testing.assert_allclose(action, np.clip(expected, -1, 1), atol=1e-6)


def test_prediction_errors_are_the_model_losses_open_loop_terms():
    config = tiny_config(pixels=True, image_size=16, conv_width=4, decoder_width=8)
    model, target = IVGModel(config).eval(), IVGModel(config).eval()
    batch = random_batch(config, batch=3)
    errors = prediction_errors(model, batch)
    parts = losses(model, target, batch)
    assert errors["reward"] == pytest.approx(float(parts["reward"]), rel=1e-5)
    assert errors["proprio"] == pytest.approx(float(parts["proprio"]), rel=1e-5)
    # A decoder that predicts the true frames exactly has zero image error at any pooling.
    H, N = config.history, config.model_horizon
    truth = batch["observations"]["images"][:, H - 1 : H + N].clone()
    model.decoder.image.forward = lambda latent: torch.logit(truth.clamp(1e-6, 1 - 1e-6))
    for size in (16, 8):
        exact = prediction_errors(model, batch, image_size=size)
        assert exact["image"] < 1e-10 and exact["image_imagined"] < 1e-10


def test_pool_images_averages_blocks_and_rejects_other_sizes():
    images = torch.arange(2 * 6 * 4 * 4, dtype=torch.float32).reshape(2, 1, 6, 4, 4)
    pooled = pool_images(images, 2)
    assert pooled.shape == (2, 1, 6, 2, 2)
    assert pooled[1, 0, 5, 1, 0] == images[1, 0, 5, 2:, :2].mean()
    assert pool_images(images, 4) is images
    with pytest.raises(ValueError, match="cannot pool"):
        pool_images(images, 3)


# ---------------------------------------------------------------------------- training runs


def short_spec(**overrides) -> TrainSpec:
    values = dict(
        task="Reach-R",
        config=tiny_config(),
        actors=0,
        env_steps=40,
        episode_steps=20,
        warmup=5,
        metrics_period=1,
        eval_episodes=0,
    )
    return TrainSpec(**{**values, **overrides})


@pytest.mark.slow
def test_a_resumed_run_continues(tmp_path):
    run = train(short_spec(), tmp_path / "run", progress=False)
    first = read_agent_checkpoint(run / "checkpoints" / "last.pt")
    assert first["counters"]["env_steps"] == 40 and first["counters"]["updates"] > 0
    with pytest.raises(RunFolderError, match="already holds a run"):
        train(short_spec(), run, progress=False)
    with pytest.raises(ValueError, match="same task and agent configuration"):
        train(short_spec(env_steps=80, config=tiny_config(policy_horizon=0)), run, resume=True)
    train(short_spec(env_steps=80), run, resume=True, progress=False)
    assert (run / "config.json").exists() and (run / "config.resumed_at_40.json").exists()
    second = read_agent_checkpoint(run / "checkpoints" / "last.pt")
    assert second["counters"]["env_steps"] == 80
    assert second["counters"]["updates"] > first["counters"]["updates"]
    episodes = list(csv.DictReader(open(run / "episodes.csv")))
    assert [int(e["episode"]) for e in episodes] == [1, 2, 3, 4]
    updates = [int(r["updates"]) for r in csv.DictReader(open(run / "metrics.csv"))]
    assert updates == sorted(updates) and updates[-1] == second["counters"]["updates"]
    assert (run / "learning_curves.png").stat().st_size > 0


@pytest.mark.slow
@pytest.mark.parametrize("agent", ["ivg", "mpo"])
def test_a_run_stopped_and_resumed_ends_where_one_run_straight_through_does(tmp_path, agent):
    """The replay, the random streams and the update schedule are saved with the
    checkpoint (actors = 0), so 40 + 40 steps give the same parameters as 80, and the
    same greedy evaluations during training (which leave the training's streams alone)."""
    spec = short_spec(config=tiny_config(agent=agent), eval_every=20, eval_episodes=1)
    straight = train(dc.replace(spec, env_steps=80), tmp_path / "straight", progress=False)
    stopped = train(spec, tmp_path / "stopped", progress=False)
    assert (stopped / "checkpoints" / "replay.pt").is_file()
    train(dc.replace(spec, env_steps=80), stopped, resume=True, progress=False)
    a = read_agent_checkpoint(straight / "checkpoints" / "last.pt")
    b = read_agent_checkpoint(stopped / "checkpoints" / "last.pt")
    for key in ("env_steps", "episodes", "updates"):
        assert a["counters"][key] == b["counters"][key]
    assert a["counters"]["updates"] > 40  # it learned after the resume too
    for name, tensor in a["learner"]["model"].items():
        assert torch.equal(tensor, b["learner"]["model"][name]), name
    returns = [list(csv.DictReader(open(run / "episodes.csv"))) for run in (straight, stopped)]
    assert [r["return"] for r in returns[0]] == [r["return"] for r in returns[1]]
    evaluations = [list(csv.DictReader(open(r / "evaluations.csv"))) for r in (straight, stopped)]
    assert [e["env_steps"] for e in evaluations[0]] == ["20", "40", "60", "80"]
    assert [e["mean"] for e in evaluations[0]] == [e["mean"] for e in evaluations[1]]
    unevaluated = dc.replace(spec, env_steps=80, eval_every=0)
    c = read_agent_checkpoint(
        train(unevaluated, tmp_path / "c", progress=False) / "checkpoints" / "last.pt"
    )
    for name, tensor in a["learner"]["model"].items():
        assert torch.equal(tensor, c["learner"]["model"][name]), name


@pytest.mark.slow
def test_the_best_evaluation_during_training_is_kept_and_evaluated_at_the_end(
    tmp_path, monkeypatch
):
    """Evaluations every 20 steps (their returns scripted 1, 3, 2, 0 here): best.pt holds
    the parameters the second one saw, and eval_best/ evaluates them at the end."""
    import learned_systems.ivg.system as system

    real, scripted, seen = system.evaluate_agent, iter([1.0, 3.0, 2.0, 0.0]), []

    def evaluate(model, task, episodes, seed=10_000, out=None, **options):
        if out is not None:  # the final evaluations
            return real(model, task, episodes, seed, out, **options)
        assert seed == VALIDATION_SEED and not options["video"]
        seen.append({k: v.clone() for k, v in model.state_dict().items()})
        mean = next(scripted)
        return {"returns": [mean], "final_rewards": [0.5], "mean": mean, "std": 0.0}

    monkeypatch.setattr(system, "evaluate_agent", evaluate)
    spec = short_spec(env_steps=80, eval_every=20, eval_episodes=1)
    run = train(spec, tmp_path / "run", progress=False)
    evaluations = list(csv.DictReader(open(run / "evaluations.csv")))
    assert [int(e["env_steps"]) for e in evaluations] == [20, 40, 60, 80]
    assert [float(e["mean"]) for e in evaluations] == [1.0, 3.0, 2.0, 0.0]
    model, best = load_agent(run / "checkpoints" / "best.pt")
    assert best["counters"]["best_eval"] == 3.0
    for name, tensor in model.state_dict().items():
        assert torch.equal(tensor, seen[1][name]), name
    assert any(not torch.equal(seen[1][k], seen[3][k]) for k in seen[1])  # it learned on
    for folder in ("eval", "eval_best"):
        assert (run / folder / "results.json").is_file(), folder
    with pytest.raises(ValueError, match="eval_episodes"):
        train(dc.replace(spec, eval_episodes=0), tmp_path / "bad", progress=False)
    assert not (tmp_path / "bad").exists()


@pytest.mark.slow
def test_ray_actors_run_with_the_learners_parameters_and_survive_a_killed_one(
    tmp_path, kill_ray_task
):
    """Two Ray actors copy the learner's parameters at every episode's start. One is
    killed (SIGKILL) mid-episode: Ray restarts it, its episode is dropped and counted, and
    the run ends at its step budget with every counter consistent. The run is long
    enough (50 episodes) that some episode starts after the first update even on a loaded
    machine, and that the restarted actor returns episodes again (at 20 episodes the
    other actor had finished them all when a kill in the first episode was restarted)."""
    killer = kill_ray_task("EpisodeActor.episode")
    run = train(short_spec(actors=2, env_steps=1000), tmp_path / "run", progress=False)
    assert killer.killed is not None
    counters = read_agent_checkpoint(run / "checkpoints" / "last.pt")["counters"]
    episodes = list(csv.DictReader(open(run / "episodes.csv")))
    assert counters["actor_restarts"] == 1 and "actor_errors" not in counters
    assert counters["episodes"] == len(episodes) == 50
    assert counters["env_steps"] == sum(int(e["steps"]) for e in episodes) == 1000
    assert [int(e["episode"]) for e in episodes] == list(range(1, 51))
    assert {e["actor"] for e in episodes} == {"0", "1"}
    versions = [int(e["version"]) for e in episodes]
    assert versions[0] == 0 and max(versions) > 0  # later episodes began from updated weights


def test_transfer_copies_the_model_not_the_policy(tmp_path):
    config = tiny_config()
    source = Learner(config)
    save_checkpoint(tmp_path / "a.pt", source, short_spec(), {"env_steps": 0})
    learner = Learner(config)
    copied = learner.transfer_from(tmp_path / "a.pt")
    assert copied and all(k.startswith(("encoder.", "transition.", "decoder.")) for k in copied)
    own, theirs = learner.model.state_dict(), source.model.state_dict()
    for k in own:
        if k in copied:
            assert torch.equal(own[k], theirs[k]), k
        elif own[k].dim() == 2:  # weight matrices start random; LayerNorms start equal
            assert not torch.equal(own[k], theirs[k]), k
    model, _ = load_agent(tmp_path / "a.pt")
    assert not model.training
    with pytest.raises(ValueError, match="not a structdyn IVG checkpoint"):
        torch.save({"x": 1}, tmp_path / "bad.pt")
        read_agent_checkpoint(tmp_path / "bad.pt")


# ---------------------------------------------------------------------------- in the diagram


@pytest.mark.parametrize("sample", [False, True])
def test_the_policy_system_acts_as_the_actor_does(sample):
    """Greedy, the system takes the policy's mean as Acting(greedy=True) does; sampled and
    seeded alike, it draws the training actor's actions."""
    from learned_systems.ivg.system import policy_env

    torch.manual_seed(0)
    config = tiny_config()
    model = IVGModel(config).eval()
    with torch.no_grad():  # a policy that moves: a larger last layer
        model.policy.net[-1].weight.mul_(3000.0)
    env = policy_env(model, "Reach-R", episode_steps=6, sample=sample)
    acting = Acting(model, greedy=not sample, seed=7)
    observation = env.reset(seed=3)
    env.controller.seed(7)
    moved = []
    for _ in range(6):
        expected, _, _ = acting(observation)
        tcp = env.true_state().tcp
        result = env.step()
        np.testing.assert_allclose(env.last_action, expected, atol=1e-5)
        moved.append(np.linalg.norm(env.true_state().tcp - tcp))
        observation = result.observation
    assert result.truncated and max(moved) > 1e-3  # the arm follows the policy
    with pytest.raises(ValueError, match="takes no action"):
        env.reset(seed=0)
        env.step(np.zeros(5))


@pytest.mark.slow
def test_train_and_evaluate_scripts(tmp_path):
    run = tmp_path / "run"
    common = [sys.executable]
    train_args = [
        "scripts/train_ivg.py",
        "--observations",
        "state",
        "--actors",
        "0",
        "--env-steps",
        "20",
        "--episode-steps",
        "10",
        "--warmup",
        "1",
        "--eval-episodes",
        "1",
        "--learning-rate",
        "2e-4",
        "--out",
        str(run),
    ]
    result = subprocess.run(common + train_args, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    assert json.loads((run / "config.json").read_text())["spec"]["config"]["learning_rate"] == 2e-4
    for name in ("config.json", "episodes.csv", "metrics.csv", "learning_curves.png"):
        assert (run / name).exists(), name
    for name in ("eval.csv", "results.json", "video.png", "Reach-R.mcap"):
        assert (run / "eval" / name).exists(), name
    evaluate = [
        "scripts/evaluate_policy.py",
        "--checkpoint",
        str(run / "checkpoints" / "last.pt"),
        "--episodes",
        "1",
        "--episode-steps",
        "10",
        "--out",
        str(tmp_path / "eval"),
    ]
    result = subprocess.run(common + evaluate, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    assert "Reach-R: return" in result.stdout
    for name in ("config.json", "eval.csv", "video.png", "Reach-R.mcap"):
        assert (tmp_path / "eval" / name).exists(), name
    curves = [sys.executable, "scripts/plot_learning_curves.py", str(run), str(run), "--out"]
    result = subprocess.run(curves + [str(tmp_path / "c.png")], capture_output=True, text=True)
    assert result.returncode == 0 and (tmp_path / "c.png").stat().st_size > 0, result.stderr
    bad = subprocess.run(
        common + ["scripts/evaluate_policy.py", "--checkpoint", str(run / "config.json")],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert bad.returncode == 2 and "cannot read checkpoint" in bad.stderr


def test_a_pixel_agent_acts_from_the_cameras_and_shows_its_predictions(tmp_path):
    from learned_systems.ivg.system import evaluate_agent

    config = tiny_config(pixels=True, image_size=16, conv_width=4, decoder_width=8)
    model = IVGModel(config)
    summary = evaluate_agent(model, "Reach-R", 1, out=tmp_path, episode_steps=10, progress=False)
    assert len(summary["returns"]) == 1 and np.isfinite(summary["mean"])
    rows = list(csv.DictReader(open(tmp_path / "eval.csv")))
    assert rows[0]["steps"] == "10"
    for name in ("predictions.png", "video.png", "Reach-R.mcap"):
        assert (tmp_path / name).stat().st_size > 0, name


@pytest.mark.slow
def test_the_reductions_script_trains_each_variant_on_the_same_data(tmp_path):
    out = tmp_path / "reductions"
    args = ["--image-size", "16", "--episodes", "2", "--held-out", "1", "--episode-steps", "20"]
    args += ["--updates", "30", "--eval-sequences", "4", "--out", str(out)]
    only = ["--only", "cpu", "cpu, 16x16 images"]
    script = [sys.executable, "scripts/ivg_reductions.py"]
    result = subprocess.run(script + args + only, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    rows = list(csv.DictReader(open(out / "metrics.csv")))
    for variant in ("cpu", "cpu, 16x16 images"):
        mine = [r for r in rows if r["variant"] == variant]
        # evaluated at the start, at the milestone of 25 updates and at the end
        assert [int(r["updates"]) for r in mine] == [0, 25, 30]
        assert all(np.isfinite(float(r[k])) for r in mine for k in ("reward", "image"))
    for name in ("config.json", "results.json", "table.md", "curves.png", "held_out.mcap"):
        assert (out / name).stat().st_size > 0, name
    assert len(list((out / "checkpoints").glob("*.pt"))) == 2
    again = subprocess.run(script + args, capture_output=True, text=True, timeout=600)
    assert again.returncode == 2 and "not empty" in again.stderr


def test_the_noisy_behaviour_reports_its_gaussian_log_probability(monkeypatch):
    monkeypatch.syspath_prepend("scripts")
    from ivg_reductions import NoisyBehaviour

    behaviour = NoisyBehaviour(None, lambda env: np.full(5, 0.8), noise=0.5, seed=0)
    behaviour.reset()
    for _ in range(3):
        action, sample, log_prob = behaviour({})
        expected = torch.distributions.Normal(0.8, 0.5).log_prob(torch.as_tensor(sample)).sum()
        assert log_prob == pytest.approx(float(expected), rel=1e-6)
        np.testing.assert_array_equal(action, np.clip(sample, -1, 1))
