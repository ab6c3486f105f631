"""Networks shared by the algorithms: MLP, squashed-Gaussian actor, fused twin critic, projection head."""

import math

import torch
import torch.nn.functional as F
from torch import nn


def mlp(in_dim: int, hidden: tuple[int, ...] | list[int], out_dim: int) -> nn.Sequential:
    """ReLU MLP ``in -> hidden... -> out`` with a linear output."""
    layers: list[nn.Module] = []
    for width in hidden:
        layers += [nn.Linear(in_dim, width), nn.ReLU(inplace=True)]  # in place: saves one allocation
        in_dim = width
    layers.append(nn.Linear(in_dim, out_dim))
    return nn.Sequential(*layers)


class SquashedGaussianActor(nn.Module):
    """a = tanh(mean(s) + std(s) * eps): the policy of eq. (10); one head outputs mean and log-std."""

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        hidden: tuple[int, ...] | list[int],
        log_std_min: float = -20.0,
        log_std_max: float = 2.0,
    ):
        super().__init__()
        self.act_dim = act_dim
        self.net = mlp(obs_dim, hidden, 2 * act_dim)
        self.log_std_min, self.log_std_max = log_std_min, log_std_max

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        mean, log_std = self.net(obs).split(self.act_dim, dim=-1)
        return mean, log_std.clamp(self.log_std_min, self.log_std_max)

    def sample(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Reparameterised action, its log-probability (B,) and the deterministic action tanh(mean)."""
        mean, log_std = self(obs)
        std = log_std.exp()
        noise = torch.randn_like(mean)
        pre_tanh = mean + std * noise
        action = torch.tanh(pre_tanh)
        # Gaussian log-density minus log|d tanh/du| = 2 (log 2 - u - softplus(-2u)), numerically stable
        log_prob = (
            -0.5 * noise.pow(2)
            - log_std
            - 0.5 * math.log(2 * math.pi)
            - 2.0 * (math.log(2.0) - pre_tanh - F.softplus(-2.0 * pre_tanh))
        ).sum(-1)
        return action, log_prob, torch.tanh(mean)

    def log_prob(self, obs: torch.Tensor, action: torch.Tensor, eps: float = 1e-4) -> torch.Tensor:
        """log pi(action | obs) for given actions in [-1, 1] (clipped by eps before atanh)."""
        mean, log_std = self(obs)
        pre_tanh = torch.atanh(action.clamp(-1.0 + eps, 1.0 - eps))
        z = (pre_tanh - mean) / log_std.exp()
        return (
            -0.5 * z.pow(2)
            - log_std
            - 0.5 * math.log(2 * math.pi)
            - 2.0 * (math.log(2.0) - pre_tanh - F.softplus(-2.0 * pre_tanh))
        ).sum(-1)

    def deterministic(self, obs: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self(obs)[0])

    @torch.no_grad()
    def reset_log_std(self, value: float) -> None:
        """Make the log-std head output the constant ``value`` (used after BC pretraining)."""
        last: nn.Linear = self.net[-1]
        last.weight[self.act_dim :].zero_()
        last.bias[self.act_dim :].fill_(value)

    def mean_layers(self) -> list[tuple[torch.Tensor, torch.Tensor]]:
        """(weight, bias) of each layer, the last one cut to the mean rows: the exported policy."""
        linears = [m for m in self.net if isinstance(m, nn.Linear)]
        out = [(m.weight, m.bias) for m in linears[:-1]]
        out.append((linears[-1].weight[: self.act_dim], linears[-1].bias[: self.act_dim]))
        return out


class TwinCritic(nn.Module):
    """n Q-networks on concat(s, a) evaluated as one batched matmul per layer; returns (n, B).

    ``layer_norm`` normalises every hidden layer before its ReLU (RLPD / IBRL critics): it bounds how
    far Q extrapolates off the data, which is what the actor climbs when it starts to move.
    """

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        hidden: tuple[int, ...] | list[int],
        n: int = 2,
        layer_norm: bool = False,
    ):
        super().__init__()
        self.layer_norm = layer_norm
        dims = [obs_dim + act_dim, *hidden, 1]
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for d_in, d_out in zip(dims[:-1], dims[1:], strict=True):
            bound = 1.0 / math.sqrt(d_in)  # same init as nn.Linear
            self.weights.append(nn.Parameter(torch.empty(n, d_in, d_out).uniform_(-bound, bound)))
            self.biases.append(nn.Parameter(torch.empty(n, 1, d_out).uniform_(-bound, bound)))
        self.n = n

    def forward(self, obs: torch.Tensor, action: torch.Tensor, detach_params: bool = False) -> torch.Tensor:
        """Q-values (n, B). ``detach_params`` lets gradients reach only the inputs (actor loss)."""
        x = torch.cat([obs, action], dim=-1)
        ws, bs = list(self.weights), list(self.biases)
        if detach_params:
            ws, bs = [w.detach() for w in ws], [b.detach() for b in bs]
        h = torch.baddbmm(bs[0], x.expand(self.n, *x.shape), ws[0])
        for w, b in zip(ws[1:], bs[1:], strict=True):
            if self.layer_norm:
                h = F.layer_norm(h, h.shape[-1:])
            h = torch.baddbmm(b, torch.relu_(h), w)
        return h.squeeze(-1)


class ProjectionHead(nn.Module):
    """g(s, a): MLP 2 x 256 -> 128 mapping state-action pairs to the contrastive latent space."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: tuple[int, ...] | list[int], out_dim: int):
        super().__init__()
        self.net = mlp(obs_dim + act_dim, hidden, out_dim)

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.net(torch.cat([obs, action], dim=-1))


def adam(params, lr: float, weight_decay: float = 0.0) -> torch.optim.Adam:
    """Adam with the fused kernel where torch has one for the parameters' device."""
    params = list(params)
    try:
        return torch.optim.Adam(params, lr=lr, weight_decay=weight_decay, fused=True)
    except (RuntimeError, ValueError):
        return torch.optim.Adam(params, lr=lr, weight_decay=weight_decay, foreach=True)


@torch.no_grad()
def polyak(target: nn.Module, source: nn.Module, tau: float) -> None:
    """target <- tau * source + (1 - tau) * target, in one foreach kernel."""
    torch._foreach_lerp_(list(target.parameters()), list(source.parameters()), tau)
