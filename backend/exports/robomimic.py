"""Export a dataset as a robomimic HDF5 file: data/demo_i/{obs, next_obs, actions, rewards, dones, states}."""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path

import h5py
import numpy as np
from sqlalchemy.orm import Session

from backend.exports.common import DEFAULT_LABELS, GYM_IDS, exportable_episodes

GYM_TYPE = 2
"""robomimic's `EnvType.GYM_TYPE`: the tasks are Gymnasium environments (`env_args["type"]`)."""
VALID_EVERY = 10
"""One demo in ten (counted from the newest) goes to `mask/valid`, the rest to `mask/train`."""


def _masks(n: int) -> tuple[list[str], list[str]]:
    """Disjoint train and validation demo names; a single demo trains and nothing validates."""
    valid = {i for i in range(n - 1, -1, -VALID_EVERY)} if n > 1 else set()
    return [f"demo_{i}" for i in range(n) if i not in valid], [f"demo_{i}" for i in sorted(valid)]


def export_robomimic(session: Session, dataset: str, out_path: Path | str,
                     labels: Iterable[str] = DEFAULT_LABELS) -> dict[str, int]:
    """Write `dataset` to `out_path` (low-dim obs key `state`); returns episode and frame counts."""
    episodes = exportable_episodes(session, dataset, labels)
    tasks = sorted({ep.task for ep in episodes})
    if len(tasks) > 1:
        raise ValueError(f"a robomimic file holds one environment; these episodes are of tasks {tasks}")
    task = tasks[0]
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    total = 0
    with h5py.File(out, "w") as f:
        data = f.create_group("data")
        for i, ep in enumerate(episodes):
            a = ep.arrays
            state, n = a["observation.state"].astype(np.float32), len(a["action"])
            demo = data.create_group(f"demo_{i}")
            demo.attrs["num_samples"] = n
            demo.attrs["dexlab_episode_id"] = ep.id
            demo.attrs["label"] = ep.label
            demo.create_dataset("states", data=state)
            demo.create_dataset("actions", data=a["action"].astype(np.float32))
            demo.create_dataset("rewards", data=a["next.reward"].astype(np.float32))
            demo.create_dataset("dones", data=a["next.done"].astype(np.int64))
            demo.create_dataset("obs/state", data=state)
            demo.create_dataset("next_obs/state", data=ep.next_states)
            total += n
        data.attrs["total"] = total
        data.attrs["env_args"] = json.dumps({"env_name": GYM_IDS.get(task, f"dexlab/{task}"), "type": GYM_TYPE,
                                             "env_kwargs": {"task": task}})
        for name, demos in zip(("train", "valid"), _masks(len(episodes)), strict=True):
            f.create_dataset(f"mask/{name}", data=np.array(demos, dtype="S"))
    return {"episodes": len(episodes), "frames": total}
