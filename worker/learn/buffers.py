"""Replay buffer on preallocated tensors, sampled with torch indices (no per-sample Python work)."""

from typing import NamedTuple

import numpy as np
import torch


class Batch(NamedTuple):
    obs: torch.Tensor
    actions: torch.Tensor
    rewards: torch.Tensor
    next_obs: torch.Tensor
    dones: torch.Tensor
    """1.0 where the transition ended the episode by termination (not by a time limit)."""
    floors: torch.Tensor | None = None
    """A known lower bound on the transition's value: the return a demonstration earned from there on
    (-inf where none is known, i.e. on the policy's own transitions)."""


def concat(a: Batch, b: Batch) -> Batch:
    """The transitions of both batches (both sampled from replay buffers, so both carry floors)."""
    return Batch(*(torch.cat([x, y]) for x, y in zip(a, b, strict=True)))


class ReplayBuffer:
    """Ring buffer of (s, a, r, s', done, floor); a buffer built from demonstrations is never written again."""

    FIELDS = ("obs", "actions", "rewards", "next_obs", "dones", "floors")

    def __init__(self, capacity: int, obs_dim: int, act_dim: int, device: torch.device | str = "cpu"):
        self.capacity, self.device = int(capacity), torch.device(device)
        self.obs = torch.zeros(self.capacity, obs_dim, device=self.device)
        self.actions = torch.zeros(self.capacity, act_dim, device=self.device)
        self.rewards = torch.zeros(self.capacity, device=self.device)
        self.next_obs = torch.zeros(self.capacity, obs_dim, device=self.device)
        self.dones = torch.zeros(self.capacity, device=self.device)
        self.floors = torch.full((self.capacity,), -torch.inf, device=self.device)
        self.ptr = 0
        self.size = 0

    def __len__(self) -> int:
        return self.size

    def add(
        self, obs: np.ndarray, action: np.ndarray, reward: float, next_obs: np.ndarray, done: bool
    ) -> None:
        i = self.ptr
        self.obs[i] = torch.as_tensor(obs)
        self.actions[i] = torch.as_tensor(action)
        self.rewards[i] = float(reward)
        self.next_obs[i] = torch.as_tensor(next_obs)
        self.dones[i] = float(done)
        self.floors[i] = -torch.inf
        self.ptr = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def extend(
        self,
        obs: np.ndarray,
        actions: np.ndarray,
        rewards: np.ndarray,
        next_obs: np.ndarray,
        dones: np.ndarray,
        floors: np.ndarray | None = None,
    ) -> None:
        """Append many transitions at once (they must fit without wrapping); ``floors`` defaults to -inf."""
        n = len(obs)
        if self.ptr + n > self.capacity:
            raise ValueError(f"{n} transitions do not fit at position {self.ptr} of {self.capacity}")
        sl = slice(self.ptr, self.ptr + n)
        floors = np.full(n, -np.inf) if floors is None else floors
        for name, arr in zip(self.FIELDS, (obs, actions, rewards, next_obs, dones, floors), strict=True):
            getattr(self, name)[sl] = torch.as_tensor(np.asarray(arr, dtype=np.float32), device=self.device)
        self.ptr = (self.ptr + n) % self.capacity
        self.size = min(self.size + n, self.capacity)

    def sample(self, n: int) -> Batch:
        """n transitions uniformly with replacement."""
        idx = torch.randint(0, self.size, (n,), device=self.device)
        return self.take(idx)

    def sample_unique(self, n: int) -> Batch:
        """min(n, size) distinct transitions (the contrastive batch needs distinct negatives)."""
        idx = torch.randperm(self.size, device=self.device)[: min(n, self.size)]
        return self.take(idx)

    def take(self, idx: torch.Tensor) -> Batch:
        return Batch(*(getattr(self, name).index_select(0, idx) for name in self.FIELDS))

    def state_tensors(self) -> dict[str, torch.Tensor]:
        """The filled part of the buffer (for checkpoints), plus its ring position."""
        out = {name: getattr(self, name)[: self.size].cpu().clone() for name in self.FIELDS}
        out["ptr"] = torch.tensor([self.ptr, self.size], dtype=torch.int64)
        return out

    def load_state_tensors(self, tensors: dict[str, torch.Tensor]) -> None:
        self.ptr, self.size = (int(v) for v in tensors["ptr"])
        for name in self.FIELDS:
            if name in tensors:  # checkpoints from before `floors` lack it: -inf, as the policy's own data
                getattr(self, name)[: self.size] = tensors[name].to(self.device)
