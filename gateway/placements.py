"""Episode seeds whose object placements spread over the workspace, for demonstrations that cover it.

Fifteen demonstrations at random placements can leave a corner of the workspace empty: the bottle's
15 gateway-recorded demos had a single placement right of -5 degrees. An operator is told to vary the
placement; the simulated headset does the same by picking, among many candidate reset seeds, a set whose
object positions are far apart. (On the bottle, covering the corner did not lift the fine-tuned policy
there: the scripted demonstrator fails in it too, docs/results.md D10.)
"""

from __future__ import annotations

import numpy as np


def spread_seeds(task: str, base: int, n: int, candidates_per_episode: int = 20) -> list[int]:
    """``n`` reset seeds from ``base, base + 1, ...`` chosen by farthest-point sampling of the object's xy.

    The first pick is the candidate nearest the mean placement; each next one is the candidate farthest
    from every pick so far. Returns the seeds in ascending order (deterministic for a given base).
    """
    pool = [base + k for k in range(n * candidates_per_episode)]
    points = object_placements(task, pool)
    chosen = [int(np.argmin(np.linalg.norm(points - points.mean(0), axis=1)))]
    nearest = np.linalg.norm(points - points[chosen[0]], axis=1)
    while len(chosen) < min(n, len(pool)):
        pick = int(np.argmax(nearest))
        chosen.append(pick)
        nearest = np.minimum(nearest, np.linalg.norm(points - points[pick], axis=1))
    return sorted(pool[i] for i in chosen)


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
