"""PPO (clipped surrogate, GAE) baseline with a 2 x 256 Gaussian policy and a separate value network.

The policy's action is Gaussian with a state-independent log-std; the environment receives it clipped to
[-1, 1], and the deterministic (exported) action is the clipped mean. Time-limit truncations bootstrap
with gamma * V(final observation) folded into the last reward.
"""

import torch
from torch import nn

from worker.learn.config import PPOConfig
from worker.learn.nets import adam, mlp


class GaussianPolicy(nn.Module):
    def __init__(self, obs_dim: int, act_dim: int, hidden: tuple[int, ...], log_std_init: float):
        super().__init__()
        self.mean = mlp(obs_dim, hidden, act_dim)
        with torch.no_grad():
            self.mean[-1].weight.mul_(0.01)  # start near the zero action
            self.mean[-1].bias.zero_()
        self.log_std = nn.Parameter(torch.full((act_dim,), float(log_std_init)))

    def dist(self, obs: torch.Tensor) -> torch.distributions.Normal:
        return torch.distributions.Normal(self.mean(obs), self.log_std.exp(), validate_args=False)

    def mean_layers(self) -> list[tuple[torch.Tensor, torch.Tensor]]:
        return [(m.weight, m.bias) for m in self.mean if isinstance(m, nn.Linear)]


class PPO:
    """On-policy learner; the runner feeds it one transition at a time and calls update when full."""

    def __init__(self, cfg: PPOConfig, obs_dim: int, act_dim: int, device: torch.device):
        self.cfg, self.device = cfg, device
        self.actor = GaussianPolicy(obs_dim, act_dim, cfg.hidden_sizes, cfg.log_std_init).to(device)
        self.value = mlp(obs_dim, cfg.hidden_sizes, 1).to(device)
        self.opt = adam([*self.actor.parameters(), *self.value.parameters()], cfg.lr)
        n = cfg.n_steps
        self.storage = {
            "obs": torch.zeros(n, obs_dim, device=device),
            "actions": torch.zeros(n, act_dim, device=device),
            "log_probs": torch.zeros(n, device=device),
            "values": torch.zeros(n, device=device),
            "rewards": torch.zeros(n, device=device),
            "dones": torch.zeros(n, device=device),
        }
        self.pos = 0

    @torch.no_grad()
    def act(self, obs: torch.Tensor, deterministic: bool = False) -> torch.Tensor:
        return self.actor.mean(obs).clamp(-1.0, 1.0) if deterministic else self.actor.dist(obs).sample()

    @torch.no_grad()
    def policy_step(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Sampled (unclipped) action, its log-probability and the state value for one observation."""
        dist = self.actor.dist(obs)
        action = dist.sample()
        return action, dist.log_prob(action).sum(-1), self.value(obs).squeeze(-1)

    @torch.no_grad()
    def store(
        self,
        obs: torch.Tensor,
        action: torch.Tensor,
        log_prob: torch.Tensor,
        value: torch.Tensor,
        reward: float,
        terminated: bool,
        truncated: bool,
        next_obs: torch.Tensor,
    ) -> None:
        if truncated and not terminated:  # time limit: bootstrap from the final observation
            reward = reward + self.cfg.gamma * float(self.value(next_obs))
        s, i = self.storage, self.pos
        s["obs"][i], s["actions"][i], s["log_probs"][i], s["values"][i] = obs, action, log_prob, value
        s["rewards"][i], s["dones"][i] = reward, float(terminated or truncated)
        self.pos += 1

    def full(self) -> bool:
        return self.pos >= self.cfg.n_steps

    def update(self, next_obs: torch.Tensor, should_stop=lambda: False) -> dict[str, torch.Tensor]:
        """GAE over the rollout, then n_epochs of clipped-surrogate minibatch updates."""
        cfg, s = self.cfg, self.storage
        with torch.no_grad():
            next_value = self.value(next_obs).squeeze(-1)
            advantages = torch.zeros_like(s["rewards"])
            gae = torch.zeros((), device=self.device)
            for t in reversed(range(cfg.n_steps)):
                nonterminal = 1.0 - s["dones"][t]
                v_next = next_value if t == cfg.n_steps - 1 else s["values"][t + 1]
                delta = s["rewards"][t] + cfg.gamma * v_next * nonterminal - s["values"][t]
                gae = delta + cfg.gamma * cfg.gae_lambda * nonterminal * gae
                advantages[t] = gae
            returns = advantages + s["values"]
        metrics: dict[str, torch.Tensor] = {}
        for _ in range(cfg.n_epochs):
            for idx in torch.randperm(cfg.n_steps, device=self.device).split(cfg.batch_size):
                metrics = self._minibatch(idx, advantages[idx], returns[idx])
            if should_stop() or (
                cfg.target_kl is not None and metrics["diag/approx_kl"] > 1.5 * cfg.target_kl
            ):
                break
        self.pos = 0
        return metrics

    def _minibatch(
        self, idx: torch.Tensor, adv: torch.Tensor, returns: torch.Tensor
    ) -> dict[str, torch.Tensor]:
        cfg, s = self.cfg, self.storage
        dist = self.actor.dist(s["obs"][idx])
        log_prob = dist.log_prob(s["actions"][idx]).sum(-1)
        log_ratio = log_prob - s["log_probs"][idx]
        ratio = log_ratio.exp()
        if len(idx) > 1:
            adv = (adv - adv.mean()) / (adv.std() + 1e-8)
        policy_loss = torch.max(
            -adv * ratio, -adv * ratio.clamp(1 - cfg.clip_range, 1 + cfg.clip_range)
        ).mean()
        value_loss = 0.5 * (self.value(s["obs"][idx]).squeeze(-1) - returns).pow(2).mean()
        entropy = dist.entropy().sum(-1).mean()
        loss = policy_loss + cfg.vf_coef * value_loss - cfg.ent_coef * entropy
        self.opt.zero_grad()
        loss.backward()
        nn.utils.clip_grad_norm_([*self.actor.parameters(), *self.value.parameters()], cfg.max_grad_norm)
        self.opt.step()
        with torch.no_grad():
            approx_kl = ((ratio - 1) - log_ratio).mean()
        return {
            "losses/actor_loss": policy_loss.detach(),
            "losses/value_loss": value_loss.detach(),
            "losses/entropy": entropy.detach(),
            "diag/approx_kl": approx_kl,
        }

    def state_dict(self) -> dict:
        return {
            "actor": self.actor.state_dict(),
            "value": self.value.state_dict(),
            "opt": self.opt.state_dict(),
            "storage": {k: v.clone() for k, v in self.storage.items()},
            "pos": self.pos,
        }

    def load_state_dict(self, state: dict) -> None:
        self.actor.load_state_dict(state["actor"])
        self.value.load_state_dict(state["value"])
        self.opt.load_state_dict(state["opt"])
        for k, v in state["storage"].items():
            self.storage[k].copy_(v)
        self.pos = int(state["pos"])
        if self.pos:  # the resumed run starts a fresh episode: do not bootstrap across the cut
            self.storage["dones"][self.pos - 1] = 1.0
