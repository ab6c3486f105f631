"""Aggregate statistics over seeds: interquartile mean and its stratified bootstrap interval."""

from __future__ import annotations

import numpy as np


def iqm(values: np.ndarray) -> float:
    """Interquartile mean (the mean of the middle 50 %, as rliable's trim_mean(x, 0.25))."""
    x = np.sort(np.asarray(values, dtype=float).ravel())
    if x.size == 0:
        return float("nan")
    cut = int(0.25 * x.size)
    return float(x[cut:x.size - cut].mean())


def bootstrap_ci(values: np.ndarray, stat=iqm, reps: int = 2000, seed: int = 0,  # noqa: ANN001
                 level: float = 0.95) -> tuple[float, float]:
    """Percentile bootstrap interval of `stat` over resampled seeds."""
    x = np.asarray(values, dtype=float).ravel()
    if x.size == 0:
        return float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    samples = np.array([stat(rng.choice(x, size=x.size, replace=True)) for _ in range(reps)])
    tail = (1.0 - level) / 2
    return float(np.quantile(samples, tail)), float(np.quantile(samples, 1 - tail))
