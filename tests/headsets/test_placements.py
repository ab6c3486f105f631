"""Spread placements: the simulated headset's demos cover the workspace instead of 15 random draws."""

import numpy as np

from gateway.placements import object_placements, spread_seeds


def _closest_pair(points: np.ndarray) -> float:
    d = np.linalg.norm(points[:, None] - points[None], axis=-1)
    return float(d[np.triu_indices(len(points), 1)].min())


def test_spread_seeds_are_distinct_deterministic_and_farther_apart_than_consecutive_ones():
    seeds = spread_seeds("bottle", 3000, 15, candidates_per_episode=10)
    assert len(set(seeds)) == 15 and seeds == sorted(seeds) and seeds == spread_seeds("bottle", 3000, 15, 10)
    assert all(3000 <= s < 3150 for s in seeds)
    spread = object_placements("bottle", seeds)
    consecutive = object_placements("bottle", list(range(3000, 3015)))
    assert _closest_pair(spread) > 1.5 * _closest_pair(consecutive)
