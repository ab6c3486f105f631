"""Behaviour cloning (Algorithm 1, Phase 1): L_BC = E ||tanh(mean(s_E)) - a_E||^2.

Used on its own (algorithm ``bc``) and as the pretraining phase of BC+SAC and CL-SAC.
"""

import torch

from worker.learn.buffers import ReplayBuffer
from worker.learn.config import BCConfig
from worker.learn.nets import SquashedGaussianActor, adam


class BC:
    """Regresses the actor's deterministic (tanh mean) action onto expert actions."""

    def __init__(self, actor: SquashedGaussianActor, lr: float, weight_decay: float = 0.0):
        self.actor = actor
        self.opt = adam(actor.parameters(), lr, weight_decay)

    @classmethod
    def from_config(cls, cfg: BCConfig, obs_dim: int, act_dim: int, device: torch.device) -> "BC":
        return cls(
            SquashedGaussianActor(obs_dim, act_dim, cfg.hidden_sizes).to(device),
            cfg.bc_lr,
            cfg.bc_weight_decay,
        )

    @torch.no_grad()
    def act(self, obs: torch.Tensor, deterministic: bool = True) -> torch.Tensor:
        return self.actor.deterministic(obs)

    def update(self, demos: ReplayBuffer, batch_size: int) -> dict[str, torch.Tensor]:
        batch = demos.sample(batch_size)
        loss = (self.actor.deterministic(batch.obs) - batch.actions).pow(2).mean()
        self.opt.zero_grad()
        loss.backward()
        self.opt.step()
        return {"losses/bc_loss": loss.detach()}

    def state_dict(self) -> dict:
        return {"actor": self.actor.state_dict(), "opt": self.opt.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        self.actor.load_state_dict(state["actor"])
        self.opt.load_state_dict(state["opt"])


def pretrain(
    actor: SquashedGaussianActor,
    demos: ReplayBuffer,
    updates: int,
    lr: float,
    batch_size: int,
    weight_decay: float = 0.0,
    should_stop=lambda: False,
) -> float:
    """Phase 1 for BC+SAC / CL-SAC: BC-train ``actor`` in place; returns the last BC loss."""
    bc = BC(actor, lr, weight_decay)
    loss = torch.tensor(float("nan"))
    for i in range(updates):
        loss = bc.update(demos, batch_size)["losses/bc_loss"]
        if i % 100 == 0 and should_stop():
            break
    return float(loss)
