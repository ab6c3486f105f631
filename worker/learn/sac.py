"""Soft actor-critic (eqs. 8-10 without the contrastive term); BC+SAC is this agent, BC-initialised.

One update reads in paper order: soft target under no_grad (eq. 9), twin-critic Bellman loss (eq. 8),
actor loss (eq. 10), temperature, Polyak averaging of the target critics. Speed choices (see
benchmarks/learner_speed.py): both critics run as one batched matmul per layer, the actor loss reaches
the critics' inputs but not their weights (no wasted weight gradients), fused Adam, one foreach lerp for
Polyak, and metrics stay tensors until the runner logs them (no per-update host sync).
"""

import copy
import math

import torch

from worker.learn.averaging import ExportedAverage
from worker.learn.buffers import Batch
from worker.learn.config import SACConfig
from worker.learn.nets import SquashedGaussianActor, TwinCritic, adam, polyak


class SAC(ExportedAverage):
    """Twin-critic SAC with auto-tuned (or fixed) temperature."""

    def __init__(self, cfg: SACConfig, obs_dim: int, act_dim: int, device: torch.device):
        self.cfg, self.device = cfg, device
        self.actor = SquashedGaussianActor(
            obs_dim, act_dim, cfg.hidden_sizes, cfg.log_std_min, cfg.log_std_max
        ).to(device)
        self.critic = TwinCritic(
            obs_dim, act_dim, cfg.hidden_sizes, n=cfg.num_critics, layer_norm=cfg.critic_layer_norm
        ).to(device)
        self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)
        self.log_alpha = torch.tensor(math.log(cfg.alpha), device=device, requires_grad=cfg.autotune)
        self.target_entropy = -float(act_dim) if cfg.target_entropy is None else cfg.target_entropy
        self.actor_lr = getattr(cfg, "actor_lr", None) or cfg.lr
        self.actor_opt = adam(self.actor.parameters(), self.actor_lr)
        self.critic_opt = adam(self.critic.parameters(), cfg.lr)
        self.alpha_opt = adam([self.log_alpha], cfg.lr) if cfg.autotune else None
        self.needs_expert_batch = getattr(cfg, "bc_reg_weight", 0.0) > 0
        self.critic_updates = 0
        self.actor_updates = 0
        self.prior_weight = getattr(cfg, "prior_reg_weight", 0.0)
        self.shift_weight = getattr(cfg, "prior_shift_weight", 0.0)
        needs_prior = self.prior_weight or self.shift_weight
        self.prior = copy.deepcopy(self.actor).requires_grad_(False) if needs_prior else None
        self.anchor_kept: dict[str, torch.Tensor] = {}
        """Fraction of the states the last actor update anchored, per anchor (``anchor_q_filter``)."""
        self.init_average(getattr(cfg, "export_ema_tau", 0.0))

    def set_actor_lr_fraction(self, fraction: float) -> None:
        """Scale the actor's learning rate to ``fraction`` of actor_lr (the head's, if any, stays)."""
        self.actor_opt.param_groups[0]["lr"] = self.actor_lr * fraction

    @torch.no_grad()
    def act(self, obs: torch.Tensor, deterministic: bool = False) -> torch.Tensor:
        return self.actor.deterministic(obs) if deterministic else self.actor.sample(obs)[0]

    def update(
        self, batch: Batch, expert: Batch | None = None, update_actor: bool = True
    ) -> dict[str, torch.Tensor]:
        """One gradient step of critics (and, unless warming up the critics, actor and alpha)."""
        alpha = self.log_alpha.detach().exp()
        with torch.no_grad():  # eq. (9): soft target from the target critics and a fresh next action
            next_action, next_log_prob, _ = self.actor.sample(batch.next_obs)
            next_q = self.critic_target(batch.next_obs, next_action).min(0).values
            if self.cfg.backup_entropy:
                next_q = next_q - alpha * next_log_prob
            target = batch.rewards + self.cfg.gamma * (1.0 - batch.dones) * next_q
            target, floored = self._floor(target, batch.floors)
        q = self.critic(batch.obs, batch.actions)
        qf_loss = 0.5 * (q - target).pow(2).mean(1).sum()  # eq. (8), summed over both critics
        self.critic_opt.zero_grad()
        qf_loss.backward()
        self.critic_opt.step()
        metrics = {
            **floored,
            "losses/qf_loss": qf_loss.detach(),
            "values/q_mean": q.detach().mean(),
            "losses/alpha": alpha,
        }
        self.critic_updates += 1
        if update_actor and self.critic_updates % self.cfg.policy_delay == 0:
            metrics.update(self._update_actor(batch.obs, alpha, expert))
        polyak(self.critic_target, self.critic, self.cfg.tau)
        return metrics

    def _floor(
        self, target: torch.Tensor, floors: torch.Tensor | None
    ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """With ``demo_return_floor``, the TD target raised to the batch's floors (the return a demonstration
        earned from there on), and the share of demo transitions the floor held up."""
        if not getattr(self.cfg, "demo_return_floor", False) or floors is None:
            return target, {}
        known = torch.isfinite(floors)
        lifted = (floors > target) & known
        return torch.maximum(target, floors), {"diag/floor_active": lifted.sum() / known.sum().clamp_min(1)}

    def _update_actor(
        self, obs: torch.Tensor, alpha: torch.Tensor, expert: Batch | None
    ) -> dict[str, torch.Tensor]:
        action, log_prob, mean_action = self.actor.sample(obs)  # reparameterisation trick
        q_pi = self.critic(obs, action, detach_params=True).min(0).values
        sac_term = (alpha * log_prob - q_pi).mean() * self._q_weight()
        self.actor_updates += 1
        loss, metrics = self.actor_objective(sac_term, q_pi, expert, self._prior_loss(obs, mean_action))
        self.actor_opt.zero_grad()
        loss.backward()
        if self.cfg.actor_grad_clip > 0:
            metrics["diag/actor_grad_norm"] = torch.nn.utils.clip_grad_norm_(
                self.actor.parameters(), self.cfg.actor_grad_clip
            )
        self.actor_opt.step()
        if self.prior is not None and getattr(self.cfg, "prior_ema_tau", 0.0):
            polyak(self.prior, self.actor, self.cfg.prior_ema_tau)
        self.update_average()
        metrics["losses/actor_loss"] = loss.detach()
        metrics.update({f"diag/{name}_anchor_kept": kept for name, kept in self.anchor_kept.items()})
        if self.alpha_opt is not None:
            alpha_loss = -(self.log_alpha * (log_prob.detach() + self.target_entropy)).mean()
            self.alpha_opt.zero_grad()
            alpha_loss.backward()
            self.alpha_opt.step()
            metrics["losses/alpha_loss"] = alpha_loss.detach()
        return metrics

    def _q_weight(self) -> float:
        """lambda of eq. (10): 1, or its ramp over the first q_weight_warmup_updates actor updates."""
        ramp = getattr(self.cfg, "q_weight_warmup_updates", 0)
        return min(1.0, (self.actor_updates + 1) / ramp) if ramp else 1.0

    def freeze_prior(self) -> None:
        """Keep the actor as it is now (after BC) as the prior of ``prior_reg_weight`` and as the start of
        the exported average (``export_ema_tau``)."""
        if self.prior is not None:
            self.prior.load_state_dict(self.actor.state_dict())
        self.start_average()

    def _prior_loss(self, obs: torch.Tensor, mean_action: torch.Tensor) -> dict[str, torch.Tensor]:
        """The anchors to the frozen BC policy on ``obs``: the MSE of the actor's mean action to the prior's
        (``prior``) and the squared batch-mean shift summed over dimensions (``shift``); empty without a prior."""
        if self.prior is None:
            return {}
        with torch.no_grad():
            prior_action = self.prior.deterministic(obs)
        losses = {}
        if self.prior_weight:
            losses["prior"] = self._anchor_mse(obs, mean_action, prior_action, "prior")
        if self.shift_weight:
            losses["shift"] = (mean_action - prior_action).mean(0).pow(2).sum()
        return losses

    def _anchor_mse(self, obs: torch.Tensor, own: torch.Tensor, reference: torch.Tensor, name: str) -> torch.Tensor:
        """MSE of ``own`` actions to ``reference`` ones; with ``anchor_q_filter``, only on the states where
        the critic values the reference action above the actor's own (Nair et al. 2018's Q-filter)."""
        if not getattr(self.cfg, "anchor_q_filter", False):
            return (own - reference).pow(2).mean()
        with torch.no_grad():
            keep = (self.critic(obs, reference).min(0).values > self.critic(obs, own).min(0).values).float()
        self.anchor_kept[name] = keep.mean()
        return (keep * (own - reference).pow(2).mean(-1)).mean()

    def actor_objective(
        self,
        sac_term: torch.Tensor,
        q_pi: torch.Tensor,
        expert: Batch | None,
        prior_losses: dict[str, torch.Tensor] | None = None,
    ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """The SAC term plus auxiliary terms; with any, the SAC term is divided by mean|Q| (q_norm)."""
        aux, metrics = self.auxiliary_loss(expert)
        weights = {"prior": self.prior_weight, "shift": self.shift_weight}
        for name, value in (prior_losses or {}).items():
            term = weights[name] * value
            aux = term if aux is None else aux + term
            metrics[f"losses/{name}_reg_loss"] = value.detach()
        if aux is None:
            return sac_term, metrics
        scale = q_pi.detach().abs().mean().clamp_min(1e-6).reciprocal()
        if self.cfg.q_norm == "none":
            scale = torch.ones_like(scale)
        metrics["diag/q_scale"] = scale
        return scale * sac_term + aux, metrics

    def auxiliary_loss(self, expert: Batch | None) -> tuple[torch.Tensor | None, dict[str, torch.Tensor]]:
        """Optional TD3+BC-style regulariser: bc_reg_weight * MSE(tanh mean(s_E), a_E)."""
        weight = getattr(self.cfg, "bc_reg_weight", 0.0)
        if not weight:
            return None, {}
        mse = self._anchor_mse(expert.obs, self.actor.deterministic(expert.obs), expert.actions, "demo")
        return weight * mse, {"losses/bc_reg_loss": mse.detach()}

    @torch.no_grad()
    def diagnostics(self, demos: Batch) -> dict[str, float]:
        """Collapse early-warnings on demonstration states (see docs/results.md, method section).

        ``q_gap``: Q(s_E, pi(s_E)) - Q(s_E, a_E) over mean|Q|; it climbing above 0 while the policy
        drifts from the demos is the critic being exploited off the data. ``entropy_share``:
        alpha * |log pi| over |Q| at the policy's actions, the weight of the entropy term in the actor
        loss. ``log_std``: the mean log-std, i.e. the exploration noise the collection uses.
        ``prior_bias``: the largest |mean signed shift| of one action dimension from the frozen BC policy
        (``shift/a<i>`` per dimension). The arm's actions are joint increments, so a small shift that
        every state shares adds up over an episode where an MSE of the same size would not.
        ``q_slope/a<i>``: the critic's mean dQ/da at the policy's mean action over mean|Q|, where the SAC term
        pulls every state's action; the shift follows its sign, right or wrong (D21).
        """
        _, log_std = self.actor(demos.obs)
        action, log_prob, det = self.actor.sample(demos.obs)
        q_demo = self.critic(demos.obs, demos.actions).min(0).values
        q_det = self.critic(demos.obs, det).min(0).values
        q_pi = self.critic(demos.obs, action).min(0).values
        scale = q_demo.abs().mean().clamp_min(1e-6)
        alpha = self.log_alpha.exp()
        return {
            "diag/q_gap": float((q_det - q_demo).mean() / scale),
            "diag/q_demo": float(q_demo.mean()),
            "diag/entropy_share": float((alpha * log_prob.abs()).mean() / q_pi.abs().mean().clamp_min(1e-6)),
            "diag/log_std": float(log_std.mean()),
            "diag/policy_entropy": float(-log_prob.mean()),
            "diag/action_saturation": float((det.abs() > 0.99).float().mean()),
            **self._prior_shift(demos.obs, det),
            **self._q_slope(demos.obs, det, scale),
        }

    def _q_slope(self, obs: torch.Tensor, det: torch.Tensor, scale: torch.Tensor) -> dict[str, float]:
        """The critic's mean dQ/da per action dimension at ``det``, over ``scale`` (gradients reach no parameter)."""
        with torch.enable_grad():
            action = det.detach().requires_grad_(True)
            q = self.critic(obs, action, detach_params=True).min(0).values
            (grad,) = torch.autograd.grad(q.sum(), action)
        return {f"q_slope/a{i}": float(v) for i, v in enumerate(grad.mean(0) / scale)}

    def _prior_shift(self, obs: torch.Tensor, det: torch.Tensor) -> dict[str, float]:
        """Mean signed shift of each action dimension from the frozen BC policy (empty without a prior)."""
        if self.prior is None:
            return {}
        shift = (det - self.prior.deterministic(obs)).mean(0)
        out = {f"shift/a{i}": float(v) for i, v in enumerate(shift)}
        out["diag/prior_bias"] = float(shift.abs().max())
        return out

    def state_dict(self) -> dict:
        out = {name: getattr(self, name).state_dict() for name in self._stateful()}
        out["log_alpha"] = self.log_alpha.detach().clone()
        out["critic_updates"] = self.critic_updates
        out["actor_updates"] = self.actor_updates
        return out

    def load_state_dict(self, state: dict) -> None:
        for name in self._stateful():
            getattr(self, name).load_state_dict(state[name])
        with torch.no_grad():
            self.log_alpha.copy_(state["log_alpha"])
        self.critic_updates = int(state.get("critic_updates", 0))
        self.actor_updates = int(state.get("actor_updates", 0))

    def _stateful(self) -> list[str]:
        names = ["actor", "critic", "critic_target", "actor_opt", "critic_opt"]
        names += ["alpha_opt"] if self.alpha_opt is not None else []
        names += ["prior"] if self.prior is not None else []
        return names + (["averaged"] if self.averaged is not None else [])
