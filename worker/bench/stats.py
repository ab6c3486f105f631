"""Aggregate statistics over runs: interquartile mean and its stratified bootstrap interval (as rliable)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def iqm(values: np.ndarray) -> float:
    """Interquartile mean (the mean of the middle 50 %, as rliable's trim_mean(x, 0.25))."""
    x = np.sort(np.asarray(values, dtype=float).ravel())
    if x.size == 0:
        return float("nan")
    cut = int(0.25 * x.size)
    return float(x[cut:x.size - cut].mean())


def stratified_bootstrap_ci(strata: Sequence[Sequence[float]], reps: int = 2000, seed: int = 0,
                            level: float = 0.95) -> tuple[float, float]:
    """Percentile interval of the IQM over all runs, resampling runs with replacement within each stratum.

    A stratum is one task's runs, so every resample keeps each task's number of runs (rliable's
    stratified bootstrap): an easy task cannot crowd out a hard one by chance.
    """
    groups = [np.asarray(s, dtype=float).ravel() for s in strata if len(s)]
    if not groups:
        return float("nan"), float("nan")
    rng = np.random.default_rng(seed)
    resampled = np.concatenate([g[rng.integers(0, g.size, size=(reps, g.size))] for g in groups], axis=1)
    resampled.sort(axis=1)
    cut = int(0.25 * resampled.shape[1])
    samples = resampled[:, cut:resampled.shape[1] - cut].mean(axis=1)
    tail = (1.0 - level) / 2
    return float(np.quantile(samples, tail)), float(np.quantile(samples, 1 - tail))


def bootstrap_ci(values: np.ndarray, reps: int = 2000, seed: int = 0, level: float = 0.95) -> tuple[float, float]:
    """Percentile bootstrap interval of the IQM over resampled runs of one stratum."""
    return stratified_bootstrap_ci([np.asarray(values, dtype=float).ravel()], reps, seed, level)
