import time

import numpy as np
import pytest
import torch
from learn_helpers import RecordingHooks, train

from worker.learn.config import ALGORITHMS


@pytest.mark.parametrize("algo", ALGORITHMS)
def test_every_algorithm_trains_end_to_end_on_the_fake_env(algo, tmp_path):
    result, hooks = train(algo, tmp_path)
    total = 200 if algo == "bc" else 300
    assert result.status == "succeeded" and result.step == total
    steps = [s for s, _ in hooks.logs]
    assert steps == sorted(set(steps)) and steps[-1] == total
    merged = {k: v for _, m in hooks.logs for k, v in m.items()}
    assert "eval/success_rate" in merged and "perf/updates_per_s" in merged
    if algo != "bc":
        assert {
            "charts/episodic_return",
            "charts/success_rate",
            "reward/dist",
            "perf/env_steps_per_s",
        } <= set(merged)
    if algo in ("sac", "bc-sac", "cl-sac"):
        assert {"losses/qf_loss", "losses/actor_loss", "losses/alpha", "values/q_mean"} <= set(merged)
    if algo == "cl-sac":
        assert {"losses/cl_loss", "diag/cl_accuracy", "diag/demo_mse"} <= set(merged)
    assert all(np.isfinite(v) for _, m in hooks.logs for v in m.values())
    assert [e["step"] for e in result.evaluations] == [150, 300] if algo != "bc" else [100, 200]
    assert result.convergence["censored"] in (True, False)
    assert 0.0 <= result.evaluation["success_ci_low"] <= result.evaluation["success_ci_high"] <= 1.0
    assert hooks.checkpoints == ([100, 200] if algo == "bc" else [100, 200, 300])


def test_cl_sac_head_and_critics_are_not_exported(tmp_path):
    result, _ = train("cl-sac", tmp_path)
    names = set(result.policy_tensors)
    assert names == {f"layers.{i}.{p}" for i in range(3) for p in ("weight", "bias")}
    assert result.policy_tensors["layers.2.weight"].shape == (8, 32)  # mean rows only, no log-std
    assert result.policy_config["algorithm"] == "cl-sac"


@pytest.mark.parametrize("algo", ["cl-sac", "ppo", "bc"])
def test_resume_continues_at_checkpoint_step_without_duplicate_metric_steps(algo, tmp_path):
    stop_at = 100 if algo == "bc" else 200
    first, hooks1 = train(algo, tmp_path, hooks=RecordingHooks(stop_after_checkpoint=stop_at))
    assert first.status == "cancelled" and first.step == stop_at
    assert hooks1.checkpoints[-1] == first.step  # cancelling writes a final checkpoint
    second, hooks2 = train(algo, tmp_path)
    assert second.status == "succeeded" and second.step == (200 if algo == "bc" else 300)
    steps1, steps2 = [s for s, _ in hooks1.logs], [s for s, _ in hooks2.logs]
    assert max(steps1) <= first.step < min(steps2)
    assert len(steps1 + steps2) == len(set(steps1 + steps2))
    assert hooks2.progress_calls[0][0] == first.step
    # the evaluation history carries over the checkpoint
    assert [e["step"] for e in second.evaluations][0] == (100 if algo == "bc" else 150)


@pytest.mark.parametrize(("change", "named"), [({"seed": 4}, "seed 3 there, 4 here"), ({"lr": 1e-4}, "config ")])
def test_resume_refuses_a_checkpoint_of_another_training(change, named, tmp_path):
    from worker.learn import checkpoint

    first, _ = train("sac", tmp_path, hooks=RecordingHooks(stop_after_checkpoint=100))
    assert first.status == "cancelled"
    left = [p.name for p in checkpoint.list_checkpoints(tmp_path)]
    with pytest.raises(ValueError, match=f"belongs to another training \\(.*{named}"):
        train("sac", tmp_path, **change)
    assert [p.name for p in checkpoint.list_checkpoints(tmp_path)] == left  # nothing overwritten
    again, _ = train("sac", tmp_path)  # the training it belongs to still resumes from it
    assert again.status == "succeeded" and again.evaluations[0]["step"] == 150


def test_resume_restores_networks_optimisers_and_buffer(tmp_path):
    from worker.learn import checkpoint

    result, _ = train("sac", tmp_path, hooks=RecordingHooks(stop_after_checkpoint=200))
    step, state = checkpoint.load_latest(tmp_path)
    assert step == result.step
    replay = state["trainer"]["replay"]
    assert replay["obs"].shape == (step, 20) and replay["ptr"].tolist() == [step, step]
    assert isinstance(next(iter(state["trainer"]["agent"]["critic_opt"]["state"])), int)
    assert state["trainer"]["updates"] == step - 49  # updates start at learning_starts = 50
    assert not any(p.name.startswith(".tmp") for p in tmp_path.iterdir())


def test_should_stop_stops_a_long_run_quickly(tmp_path):
    start = time.monotonic()
    hooks = RecordingHooks(stop=lambda: time.monotonic() - start > 1.0)
    result, _ = train(
        "sac", tmp_path, hooks=hooks, total_env_steps=1_000_000, eval_every=0, checkpoint_every=0
    )
    assert result.status == "cancelled"
    assert time.monotonic() - start < 4.0
    assert 0 < result.step < 1_000_000


def test_exported_policy_matches_actor_deterministic_action(tmp_path):
    from worker.learn.nets import SquashedGaussianActor
    from worker.learn.policy import LoadedPolicy, export_policy, sha256
    from worker.learn.runner import TrainingResult  # noqa: F401  (import path used by the worker)

    torch.manual_seed(0)
    actor = SquashedGaussianActor(20, 8, (32, 32))
    mean, std = np.full(20, 0.5, np.float32), np.full(20, 2.0, np.float32)
    weights, config = export_policy(
        actor.mean_layers(), algorithm="sac", output="tanh", normalisation=(mean, std)
    )
    assert isinstance(weights, bytes) and len(sha256(weights)) == 64
    policy = LoadedPolicy.from_bytes(weights, config)
    obs = np.random.default_rng(0).normal(size=20).astype(np.float32)
    expected = actor.deterministic(torch.as_tensor((obs - mean) / std)[None]).detach().numpy()[0]
    np.testing.assert_allclose(policy.act(obs), expected, atol=1e-5)
    assert policy.act(obs).shape == (8,) and policy.act(obs).dtype == np.float32


def test_trained_policy_bytes_reproduce_result_tensors(tmp_path):
    from worker.learn.policy import LoadedPolicy

    result, _ = train("bc", tmp_path)
    policy = LoadedPolicy.from_bytes(result.policy_bytes, result.policy_config)
    w = result.policy_tensors["layers.0.weight"].numpy()
    np.testing.assert_array_equal(policy.layers[0][0], w)


def test_awac_with_bc_updates_clones_before_its_offline_phase(tmp_path):
    def first_demo_mse(**overrides) -> float:
        hooks = RecordingHooks()
        train("awac", tmp_path / str(len(overrides)), hooks=hooks, total_env_steps=60, eval_every=0,
              checkpoint_every=0, **overrides)
        first = next(m for _, m in hooks.logs if "diag/demo_mse" in m)
        assert "diag/awac_weight_mean" in first
        return first["diag/demo_mse"]

    likelihood_from_scratch = first_demo_mse(bc_updates=0, actor_loss="likelihood", actor_lr=None)  # the paper's
    cloned = first_demo_mse(bc_updates=300)  # the fast preset: BC first, then the weighted mean-action regression
    assert cloned < 0.5 * likelihood_from_scratch
