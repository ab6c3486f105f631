"""Perception stand-in: where a real detector (the paper's YOLOv8 on a wrist stereo camera) plugs in."""

from __future__ import annotations

from typing import Protocol

import numpy as np


class ObjectDetector(Protocol):
    """Anything that turns the true object position into what the policy sees."""

    def reset(self, true_position: np.ndarray, rng: np.random.Generator) -> np.ndarray: ...

    def observe(self, true_position: np.ndarray, rng: np.random.Generator) -> np.ndarray: ...


class NoisyDetector:
    """Ground truth plus Gaussian noise; on a dropout the last detection is held (a tracker's output)."""

    def __init__(self, noise_std: float = 0.003, dropout: float = 0.02) -> None:
        if noise_std < 0 or not 0 <= dropout < 1:
            raise ValueError("noise_std must be >= 0 and dropout in [0, 1).")
        self.noise_std, self.dropout = noise_std, dropout
        self._last = np.zeros(3)

    def reset(self, true_position: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """The first frame of an episode is always a detection."""
        self._last = true_position + rng.normal(0.0, self.noise_std, 3)
        return self._last.copy()

    def observe(self, true_position: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        noise = rng.normal(0.0, self.noise_std, 3)  # drawn every step so dropout does not shift the stream
        if rng.random() >= self.dropout:
            self._last = true_position + noise
        return self._last.copy()
