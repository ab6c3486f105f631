"""AWAC (Nair et al. 2020), CORL-style, on the shared squashed-Gaussian actor and fused twin critic.

Critic: plain TD target with the policy's next action (no entropy term). Actor: weighted likelihood
  L = -E[ w(s, a) log pi(a | s) ],  w = min(exp(A / lambda), exp_adv_max),  A = Q(s, a) - Q(s, a_pi),
or (``actor_loss="mse"``) the weighted squared error of the mean action, a fixed-variance likelihood.
With ``normalize_adv`` A is divided by mean|Q| of the batch so lambda does not depend on the reward
scale (the +1000 success reward makes raw advantages of order 1e3 and every weight saturate).
The runner first trains on the demonstrations alone (``offline_updates``), then online with demo mixing.
"""

import copy

import torch

from worker.learn.averaging import ExportedAverage
from worker.learn.buffers import Batch
from worker.learn.config import AWACConfig
from worker.learn.nets import SquashedGaussianActor, TwinCritic, adam, polyak


class AWAC(ExportedAverage):
    """Advantage-weighted actor-critic."""

    needs_expert_batch = False

    def __init__(self, cfg: AWACConfig, obs_dim: int, act_dim: int, device: torch.device):
        self.cfg, self.device = cfg, device
        self.actor = SquashedGaussianActor(
            obs_dim, act_dim, cfg.hidden_sizes, cfg.log_std_min, cfg.log_std_max
        ).to(device)
        self.critic = TwinCritic(obs_dim, act_dim, cfg.hidden_sizes, layer_norm=cfg.critic_layer_norm).to(device)
        self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)
        self.actor_opt = adam(self.actor.parameters(), cfg.actor_lr or cfg.lr)
        self.critic_opt = adam(self.critic.parameters(), cfg.lr)
        self.init_average(cfg.export_ema_tau)

    @torch.no_grad()
    def act(self, obs: torch.Tensor, deterministic: bool = False) -> torch.Tensor:
        return self.actor.deterministic(obs) if deterministic else self.actor.sample(obs)[0]

    def update(
        self, batch: Batch, expert: Batch | None = None, update_actor: bool = True
    ) -> dict[str, torch.Tensor]:
        with torch.no_grad():
            next_action, _, _ = self.actor.sample(batch.next_obs)
            next_q = self.critic_target(batch.next_obs, next_action).min(0).values
            target = batch.rewards + self.cfg.gamma * (1.0 - batch.dones) * next_q
        q = self.critic(batch.obs, batch.actions)
        qf_loss = 0.5 * (q - target).pow(2).mean(1).sum()
        self.critic_opt.zero_grad()
        qf_loss.backward()
        self.critic_opt.step()
        metrics = {"losses/qf_loss": qf_loss.detach(), "values/q_mean": q.detach().mean()}
        if update_actor:
            with torch.no_grad():
                pi_action, _, _ = self.actor.sample(batch.obs)
                q_data = self.critic(batch.obs, batch.actions).min(0).values
                advantage = q_data - self.critic(batch.obs, pi_action).min(0).values
                if self.cfg.normalize_adv:
                    advantage = advantage / q_data.abs().mean().clamp_min(1e-6)
                weights = torch.exp(advantage / self.cfg.awac_lambda).clamp_max(self.cfg.exp_adv_max)
            actor_loss = (weights * self._actor_error(batch)).mean()
            self.actor_opt.zero_grad()
            actor_loss.backward()
            self.actor_opt.step()
            self.update_average()
            metrics.update(
                {"losses/actor_loss": actor_loss.detach(), "diag/awac_weight_mean": weights.mean()}
            )
        polyak(self.critic_target, self.critic, self.cfg.tau)
        return metrics

    def _actor_error(self, batch: Batch) -> torch.Tensor:
        """Per-sample loss the advantage weights multiply: -log pi(a|s), or the mean action's squared error."""
        if self.cfg.actor_loss == "mse":
            return (self.actor.deterministic(batch.obs) - batch.actions).pow(2).mean(-1)
        return -self.actor.log_prob(batch.obs, batch.actions)

    def state_dict(self) -> dict:
        return {name: getattr(self, name).state_dict() for name in self._stateful()}

    def load_state_dict(self, state: dict) -> None:
        for name in self._stateful():
            getattr(self, name).load_state_dict(state[name])

    def _stateful(self) -> list[str]:
        names = ["actor", "critic", "critic_target", "actor_opt", "critic_opt"]
        return names + (["averaged"] if self.averaged is not None else [])
