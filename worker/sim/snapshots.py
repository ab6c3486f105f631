"""Save a rendered picture of each task mid-grasp: ``python -m worker.sim.snapshots docs``."""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import worker.sim  # noqa: E402
from worker.sim.expert import ScriptedExpert  # noqa: E402

SNAPSHOT_STEP = 70  # the expert has closed the hand and started lifting


def save(task: str, path: Path) -> None:
    env = worker.sim.make_env(task, render_mode="rgb_array")
    expert = ScriptedExpert(env)
    obs, _ = env.reset(seed=0)
    expert.reset()
    for _ in range(SNAPSHOT_STEP):
        obs, _, terminated, truncated, _ = env.step(expert.act(obs))
        if terminated or truncated:
            break
    plt.imsave(path, env.render())
    env.close()


def main() -> None:
    out = Path(sys.argv[1] if len(sys.argv) > 1 else "docs")
    for task in worker.sim.TASKS:
        save(task, out / f"sim_{task}.png")


if __name__ == "__main__":
    main()
