"""Structured exploration for the critic before a BC-initialised actor starts to move.

The cloned policy's own noise is independent per step, so the replay never shows what a shift that many
steps share does, yet the actor's first updates move every state's action the same way (D19-D21 in
docs/results.md). An `EpisodeOffset` adds one constant offset to a window of consecutive steps of a
training episode; after the window the policy acts on its own again from wherever the offset left it,
so the replay holds both what the shift costs and how the policy recovers from the states it leads to.
"""

import numpy as np


class EpisodeOffset:
    """A constant action offset over a window of each episode, redrawn at every episode start.

    Args:
        std: standard deviation of each action dimension's offset (action units, actions in [-1, 1]).
        steps: length of the window in steps (0 = the whole episode).
        horizon: the episode's step limit; the window starts uniformly in [0, horizon - steps].
        act_dim: action dimensions.
        seed: seed of the offset's own RNG, so runs without offsets keep their training RNG stream.
    """

    def __init__(self, std: float, steps: int, horizon: int, act_dim: int, seed: int):
        self.std, self.steps, self.horizon, self.act_dim = std, steps, horizon, act_dim
        self.rng = np.random.default_rng(seed)
        self.offset = np.zeros(act_dim, dtype=np.float32)
        self.start = 0

    def new_episode(self) -> None:
        """Draw the next episode's offset and window start."""
        self.offset = self.rng.normal(0.0, self.std, self.act_dim).astype(np.float32)
        self.start = int(self.rng.integers(0, max(self.horizon - self.steps, 0) + 1)) if self.steps else 0

    def apply(self, action: np.ndarray, episode_step: int) -> np.ndarray:
        """``action`` plus the offset if ``episode_step`` lies in this episode's window, clipped to [-1, 1]."""
        inside = episode_step >= self.start and (not self.steps or episode_step < self.start + self.steps)
        return np.clip(action + self.offset, -1.0, 1.0).astype(np.float32) if inside else action

    def state_dict(self) -> dict:
        """The RNG, offset and window start, JSON scalars only (checkpoints are safetensors + JSON)."""
        return {"rng": self.rng.bit_generator.state, "offset": self.offset.tolist(), "start": self.start}

    def load_state_dict(self, state: dict) -> None:
        """Restore what `state_dict` returned."""
        self.rng.bit_generator.state = state["rng"]
        self.offset = np.asarray(state["offset"], dtype=np.float32)
        self.start = int(state["start"])
