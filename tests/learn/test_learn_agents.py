import pathlib

import pytest
import torch
from learn_helpers import random_batch

from worker.learn import checkpoint
from worker.learn.cl_sac import CLSAC
from worker.learn.config import config_object, resolve_config
from worker.learn.runner import run_training
from worker.learn.sac import SAC


def test_cl_sac_update_with_same_state_negatives_and_bc_regulariser():
    overrides = {
        "hidden_sizes": [16, 16],
        "cl_hidden_sizes": [16],
        "cl_dim": 8,
        "cl_same_state_negatives": 3,
        "bc_reg_weight": 0.4,
        "policy_delay": 1,
    }
    agent = CLSAC(config_object(resolve_config("cl-sac", "fast", overrides)), 20, 8, torch.device("cpu"))
    before = [p.clone() for p in agent.head.parameters()]
    metrics = agent.update(random_batch(), random_batch())
    assert {"losses/cl_loss", "diag/cl_accuracy", "losses/bc_reg_loss", "diag/q_scale"} <= set(metrics)
    assert any(not torch.equal(a, b) for a, b in zip(before, agent.head.parameters(), strict=True))


def test_critic_warmup_leaves_actor_and_alpha_untouched():
    agent = CLSAC(
        config_object(resolve_config("cl-sac", "fast", {"hidden_sizes": [16]})), 20, 8, torch.device("cpu")
    )
    actor = [p.clone() for p in agent.actor.parameters()]
    alpha = agent.log_alpha.detach().clone()
    metrics = agent.update(random_batch(), random_batch(), update_actor=False)
    assert "losses/actor_loss" not in metrics
    assert all(torch.equal(a, b) for a, b in zip(actor, agent.actor.parameters(), strict=True))
    assert torch.equal(alpha, agent.log_alpha.detach())


def test_checkpoint_round_trips_modules_and_optimisers(tmp_path: pathlib.Path):
    cfg = config_object(resolve_config("cl-sac", "fast", {"hidden_sizes": [16], "prior_reg_weight": 1.0,
                                                          "policy_delay": 2}))
    agent = CLSAC(cfg, 20, 8, torch.device("cpu"))
    agent.update(random_batch(), random_batch())
    agent.update(random_batch(), random_batch())  # policy_delay 2: the second one moves the actor
    checkpoint.save(tmp_path, 7, {"agent": agent.state_dict(), "note": [1, "x", None]})
    step, state = checkpoint.load_latest(tmp_path)
    fresh = CLSAC(cfg, 20, 8, torch.device("cpu"))
    fresh.load_state_dict(state["agent"])
    assert step == 7 and state["note"] == [1, "x", None]
    for a, b in zip(agent.head.parameters(), fresh.head.parameters(), strict=True):
        assert torch.equal(a, b)
    for a, b in zip(agent.prior.parameters(), fresh.prior.parameters(), strict=True):
        assert torch.equal(a, b)
    assert fresh.critic_updates == agent.critic_updates == 2
    opt_a, opt_b = agent.actor_opt.state_dict(), fresh.actor_opt.state_dict()
    assert torch.equal(opt_a["state"][0]["exp_avg"], opt_b["state"][0]["exp_avg"])
    assert not list(tmp_path.glob("*.pkl")) and {
        p.name for p in (tmp_path / "ckpt_000000000007").iterdir()
    } == {"state.safetensors", "state.json"}


def test_algorithms_needing_demonstrations_refuse_to_start_without(tmp_path):
    with pytest.raises(ValueError, match="needs demonstrations"):
        run_training(
            algo="cl-sac",
            task="fake",
            config={},
            seed=0,
            demos=None,
            hooks=None,
            checkpoint_dir=tmp_path,
            device="cpu",
            env_factory=lambda s: None,
        )


def test_policy_delay_updates_the_actor_every_nth_critic_update():
    agent = CLSAC(
        config_object(resolve_config("cl-sac", "fast", {"hidden_sizes": [16], "policy_delay": 2})),
        20,
        8,
        torch.device("cpu"),
    )
    assert "losses/actor_loss" not in agent.update(random_batch(), random_batch())
    assert "losses/actor_loss" in agent.update(random_batch(), random_batch())


def test_actor_lr_fraction_scales_only_the_actor_group():
    cfg = config_object(resolve_config("cl-sac", "fast", {"hidden_sizes": [16], "actor_lr_decay": True}))
    agent = CLSAC(cfg, 20, 8, torch.device("cpu"))
    agent.set_actor_lr_fraction(0.25)
    actor_group, head_group = agent.actor_opt.param_groups
    assert actor_group["lr"] == pytest.approx(0.25 * cfg.actor_lr) and head_group["lr"] == pytest.approx(cfg.lr)


def test_actor_lr_ramps_from_zero_after_the_critic_warmup_then_decays():
    from worker.learn.loops import OffPolicyTrainer

    cfg = config_object(resolve_config("cl-sac", "fast", {"critic_warmup_updates": 100,
                                                          "actor_lr_warmup_updates": 50, "actor_lr_decay": True}))
    trainer = OffPolicyTrainer.__new__(OffPolicyTrainer)  # only the schedule's state, no env
    trainer.cfg, trainer.total_steps = cfg, 1000
    trainer.updates, trainer.warmup_left = 40, 60  # still warming the critics
    assert trainer._actor_lr_fraction(step=40) == 0.0
    trainer.updates, trainer.warmup_left = 125, 0  # 25 of 50 ramp updates
    assert trainer._actor_lr_fraction(step=125) == pytest.approx(0.5 * (1 - 0.125))
    trainer.updates = 500  # past the ramp: the decay alone
    assert trainer._actor_lr_fraction(step=500) == pytest.approx(0.5)


def test_q_weight_ramps_over_the_first_actor_updates_and_survives_a_checkpoint():
    cfg = config_object(resolve_config("cl-sac", "fast", {"hidden_sizes": [16], "cl_hidden_sizes": [16],
                                                          "policy_delay": 1, "q_weight_warmup_updates": 4}))
    agent = CLSAC(cfg, 20, 8, torch.device("cpu"))
    weights = []
    for _ in range(6):
        weights.append(agent._q_weight())
        agent.update(random_batch(), random_batch())
    assert weights == pytest.approx([0.25, 0.5, 0.75, 1.0, 1.0, 1.0])
    resumed = CLSAC(cfg, 20, 8, torch.device("cpu"))
    resumed.load_state_dict(agent.state_dict())
    assert resumed.actor_updates == 6 and resumed._q_weight() == 1.0


def test_prior_shift_diagnostics_are_zero_at_the_prior_and_signed_after_a_move():
    cfg = config_object(resolve_config("cl-sac", "fast", {"hidden_sizes": [16], "cl_hidden_sizes": [16]}))
    agent = CLSAC(cfg, 20, 8, torch.device("cpu"))
    agent.freeze_prior()
    demos = random_batch(64)
    at_prior = agent.diagnostics(demos)
    assert at_prior["diag/prior_bias"] == 0.0 and {f"shift/a{i}" for i in range(8)} <= set(at_prior)
    with torch.no_grad():
        agent.actor.net[-1].bias[2] -= 0.5  # pre-tanh mean of action 2 down: every state's a2 falls
    moved = agent.diagnostics(demos)
    assert moved["shift/a2"] < -0.05 and moved["diag/prior_bias"] == pytest.approx(-moved["shift/a2"])


def test_prior_ema_tau_moves_the_prior_toward_the_actor_only_when_set():
    def prior_gap(tau: float) -> float:
        torch.manual_seed(0)
        cfg = config_object(resolve_config("cl-sac", "fast", {"hidden_sizes": [16], "cl_hidden_sizes": [16],
                                                              "policy_delay": 1, "prior_ema_tau": tau}))
        agent = CLSAC(cfg, 20, 8, torch.device("cpu"))
        agent.freeze_prior()
        for _ in range(3):
            agent.update(random_batch(), random_batch())
        return sum((a - p).abs().sum().item() for a, p in
                   zip(agent.actor.parameters(), agent.prior.parameters(), strict=True))

    assert prior_gap(0.0) > 0 and prior_gap(1.0) == 0.0


class _PreferLowFirstAction(torch.nn.Module):
    """A critic stub: Q(s, a) = -a[0], for two 'critics' (the agent takes their min)."""

    def forward(self, obs, action, detach_params=False):
        return (-action[:, 0]).expand(2, -1)


def test_the_q_filter_anchors_only_where_the_critic_prefers_the_anchor():
    cfg = config_object(resolve_config("bc-sac", "fast", {"hidden_sizes": [16], "anchor_q_filter": True}))
    agent = SAC(cfg, 20, 8, torch.device("cpu"))
    agent.critic = _PreferLowFirstAction()
    obs = torch.randn(4, 20)
    own = torch.zeros(4, 8)
    reference = torch.zeros(4, 8)
    reference[:2, 0], reference[2:, 0] = -0.5, 0.5  # the critic prefers the reference on rows 0-1 only
    mse = agent._anchor_mse(obs, own, reference, "demo")
    assert mse.item() == pytest.approx(2 * 0.25 / 8 / 4)  # only rows 0-1 count, averaged over all rows
    assert agent.anchor_kept["demo"].item() == 0.5
    cfg_off = config_object(resolve_config("bc-sac", "fast", {"hidden_sizes": [16]}))
    plain = SAC(cfg_off, 20, 8, torch.device("cpu"))
    assert plain._anchor_mse(obs, own, reference, "demo").item() == pytest.approx(0.25 / 8)


def test_cl_detach_std_keeps_the_contrastive_gradient_off_the_noise_scale():
    def log_std_grad(detach: bool) -> tuple[float, float]:
        torch.manual_seed(0)
        cfg = config_object(resolve_config("cl-sac", "fast", {
            "hidden_sizes": [16], "cl_hidden_sizes": [16], "cl_same_state_negatives": 3,
            "bc_reg_weight": 0.0, "cl_detach_std": detach}))
        agent = CLSAC(cfg, 20, 8, torch.device("cpu"))
        agent.actor.reset_log_std(-3.0)  # inside the fast clamp [-20, -1.5]
        loss, _ = agent.auxiliary_loss(random_batch(32))
        loss.backward()
        last = agent.actor.net[-1]
        return last.bias.grad[8:].abs().sum().item(), last.bias.grad[:8].abs().sum().item()

    std_grad, mean_grad = log_std_grad(detach=False)
    assert std_grad > 0 and mean_grad > 0  # the paper's form moves both
    std_grad, mean_grad = log_std_grad(detach=True)
    assert std_grad == 0 and mean_grad > 0


def test_q_slope_diagnostic_is_the_critics_mean_action_gradient_and_touches_no_parameter():
    cfg = config_object(resolve_config("bc-sac", "fast", {"hidden_sizes": [16]}))
    agent = SAC(cfg, 20, 8, torch.device("cpu"))
    demos = random_batch(64)
    slopes = agent.diagnostics(demos)
    with torch.no_grad():
        det = agent.actor.deterministic(demos.obs)
        scale = agent.critic(demos.obs, demos.actions).min(0).values.abs().mean()
        step = torch.zeros(8)
        step[3] = 1e-3
        up = agent.critic(demos.obs, det + step).min(0).values.mean()
        down = agent.critic(demos.obs, det - step).min(0).values.mean()
    assert slopes["q_slope/a3"] == pytest.approx(float((up - down) / 2e-3 / scale), rel=0.05, abs=1e-4)
    assert all(p.grad is None for p in agent.critic.parameters())
