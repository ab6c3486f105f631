"""Spread placements: the simulated headset's demos cover the workspace instead of 15 random draws."""

import numpy as np

from gateway.placements import farthest_point_order, grid_cells, object_placements, spread_seeds
from worker.sim.tasks import TASK_CLASSES


def _closest_pair(points: np.ndarray) -> float:
    d = np.linalg.norm(points[:, None] - points[None], axis=-1)
    return float(d[np.triu_indices(len(points), 1)].min())


def _cells(xy: np.ndarray) -> set[tuple[int, int]]:
    region = TASK_CLASSES["bottle"].region
    rows = np.minimum(2, ((xy[:, 0] - region.x[0]) / (region.x[1] - region.x[0]) * 3).astype(int))
    cols = np.minimum(4, ((xy[:, 1] - region.y[0]) / (region.y[1] - region.y[0]) * 5).astype(int))
    return set(zip(rows.tolist(), cols.tolist(), strict=True))


def test_grid_cells_are_distinct_near_square_and_as_many_as_asked():
    assert grid_cells(15, 0.12, 0.24) == [(i, j if i % 2 == 0 else 4 - j) for i in range(3) for j in range(5)]
    for n in (1, 5, 10, 17, 35):
        cells = grid_cells(n, 0.12, 0.24)
        assert len(cells) == len(set(cells)) == n


def test_spread_seeds_fill_every_grid_cell_and_every_prefix_is_spread():
    seeds = spread_seeds("bottle", 3000, 15)
    assert len(set(seeds)) == 15 and seeds == spread_seeds("bottle", 3000, 15)
    assert all(3000 <= s < 3300 for s in seeds)
    spread = object_placements("bottle", seeds)
    reachable = _cells(object_placements("bottle", list(range(3000, 3300))))
    assert len(reachable) == 14  # the corner under the home hand is redrawn away (docs/sim.md)
    assert _cells(spread) == reachable  # one demo in each reachable cell of the 3 x 5 grid, the 15th elsewhere
    consecutive = object_placements("bottle", list(range(3000, 3015)))
    assert _closest_pair(spread) > 1.5 * _closest_pair(consecutive)
    first5 = spread[:5]
    assert np.ptp(first5[:, 0]) > 0.05 and np.ptp(first5[:, 1]) > 0.12  # a prefix spans the region too


def test_farthest_point_order_starts_central_and_visits_each_point_once():
    points = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 0.1], [0.0, 1.0]])
    order = farthest_point_order(points)
    assert sorted(order) == [0, 1, 2, 3] and order[0] == 2
