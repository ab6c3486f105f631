"""Episode seeds whose object placements spread over the workspace, for demonstrations that cover it.

Fifteen demonstrations at random placements can leave a corner of the workspace empty (the bottle's
15 gateway-recorded demos had none of the placements right of -10 degrees, and every fine-tuned policy
failed there: docs/results.md, D10). An operator is told to vary the placement; the simulated headset
does the same by picking, among many candidate reset seeds, a set whose object positions are far apart.
"""

from __future__ import annotations

import numpy as np


def spread_seeds(task: str, base: int, n: int, candidates_per_episode: int = 20) -> list[int]:
    """``n`` reset seeds from ``base, base + 1, ...`` chosen by farthest-point sampling of the object's xy.

    The first pick is the candidate nearest the mean placement; each next one is the candidate farthest
    from every pick so far. Returns the seeds in ascending order (deterministic for a given base).
    """
    import worker.sim

    pool = [base + k for k in range(n * candidates_per_episode)]
    env = worker.sim.make_env(task)
    try:
        xy = []
        for seed in pool:
            env.reset(seed=seed)
            xy.append(env.unwrapped.object_pose()[0][:2])
    finally:
        env.close()
    points = np.asarray(xy)
    chosen = [int(np.argmin(np.linalg.norm(points - points.mean(0), axis=1)))]
    nearest = np.linalg.norm(points - points[chosen[0]], axis=1)
    while len(chosen) < min(n, len(pool)):
        pick = int(np.argmax(nearest))
        chosen.append(pick)
        nearest = np.minimum(nearest, np.linalg.norm(points - points[pick], axis=1))
    return sorted(pool[i] for i in chosen)
