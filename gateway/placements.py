"""Episode seeds whose object placements cover the workspace evenly, for demonstrations that cover it.

Fifteen demonstrations at random placements can leave part of the workspace empty: the 17 consecutive
reset seeds from 1,000 put 14 of the bottle's placements in the nearer half of the region, one only in
its farthest third (docs/results.md, D10). An operator is told to vary the placement over the table;
the simulated headset does the same by stratifying: the task's region is cut into a grid of about
``n`` cells (near-square in metres) and each chosen cell gets the first candidate seed whose placement
falls in it, so the demos follow the placement distribution without its gaps.
"""

from __future__ import annotations

import math

import numpy as np


def grid_cells(n: int, x_span: float, y_span: float) -> list[tuple[int, int]]:
    """``n`` cells (row along x, column along y) of a near-square grid over the region, spread evenly."""
    rows = max(1, min(n, round(math.sqrt(n * x_span / y_span))))
    cols = math.ceil(n / rows)
    cells = [(i, j if i % 2 == 0 else cols - 1 - j) for i in range(rows) for j in range(cols)]  # serpentine
    return [cells[math.floor(k * len(cells) / n)] for k in range(n)]


def spread_seeds(task: str, base: int, n: int, candidates_per_episode: int = 20) -> list[int]:
    """``n`` reset seeds from ``base, base + 1, ...``, one per cell of a grid over the task's region.

    A cell that no candidate reaches (the reset redraws placements touching the robot) takes the
    remaining candidate farthest from the picks so far. The seeds come in farthest-point order (first the
    one nearest the centre, then each farthest from those before it), so every prefix is spread too: a run
    that learns from the first k demos of the dataset sees the whole region. Deterministic for a given base.
    """
    from worker.sim.tasks import TASK_CLASSES

    region = TASK_CLASSES[task].region
    (x0, x1), (y0, y1) = region.x, region.y
    pool = [base + k for k in range(n * candidates_per_episode)]
    points = object_placements(task, pool)
    cells = grid_cells(n, x1 - x0, y1 - y0)
    rows, cols = max(i for i, _ in cells) + 1, max(j for _, j in cells) + 1
    cell_of = [(min(rows - 1, int((x - x0) / (x1 - x0) * rows)), min(cols - 1, int((y - y0) / (y1 - y0) * cols)))
               for x, y in points]
    chosen: list[int] = []
    for cell in cells:
        first = next((k for k, c in enumerate(cell_of) if c == cell and k not in chosen), None)
        if first is None:
            rest = [k for k in range(len(pool)) if k not in chosen]
            gaps = [min((np.linalg.norm(points[k] - points[c]) for c in chosen), default=0.0) for k in rest]
            first = rest[int(np.argmax(gaps))]
        chosen.append(first)
    return [pool[chosen[k]] for k in farthest_point_order(points[chosen])]


def farthest_point_order(points: np.ndarray) -> list[int]:
    """Indices of ``points``: the one nearest their mean first, then each farthest from all before it."""
    order = [int(np.argmin(np.linalg.norm(points - points.mean(0), axis=1)))]
    nearest = np.linalg.norm(points - points[order[0]], axis=1)
    while len(order) < len(points):
        pick = int(np.argmax(np.where(np.isin(np.arange(len(points)), order), -1.0, nearest)))
        order.append(pick)
        nearest = np.minimum(nearest, np.linalg.norm(points - points[pick], axis=1))
    return order


def object_placements(task: str, seeds: list[int]) -> np.ndarray:
    """The object's xy in the robot base frame after ``reset(seed=s)``, one row per seed."""
    import worker.sim

    env = worker.sim.make_env(task)
    try:
        xy = []
        for seed in seeds:
            env.reset(seed=seed)
            xy.append(env.unwrapped.object_pose()[0][:2])
        return np.asarray(xy)
    finally:
        env.close()
