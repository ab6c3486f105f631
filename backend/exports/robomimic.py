"""Export a dataset as a robomimic HDF5 file: data/demo_i/{obs, next_obs, actions, rewards, dones, states}."""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path

import h5py
import numpy as np
from sqlalchemy.orm import Session

from backend.exports.common import DEFAULT_LABELS, exportable_episodes


def export_robomimic(session: Session, dataset: str, out_path: Path | str,
                     labels: Iterable[str] = DEFAULT_LABELS) -> dict[str, int]:
    """Write `dataset` to `out_path` (low-dim obs key `state`); returns episode and frame counts."""
    episodes = exportable_episodes(session, dataset, labels)
    if not episodes:
        raise LookupError(f"dataset {dataset!r} has no complete episodes with labels {sorted(labels)}")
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
            # next_obs: the following state; the last step repeats its own (the post-terminal state is not stored)
            demo.create_dataset("next_obs/state", data=np.concatenate([state[1:], state[-1:]]))
            total += n
        data.attrs["total"] = total
        data.attrs["env_args"] = json.dumps({"env_name": f"dexlab/{episodes[0].task}", "env_type": "dexlab",
                                             "env_kwargs": {"task": episodes[0].task}})
        f.create_dataset("mask/train", data=np.array([f"demo_{i}" for i in range(len(episodes))], dtype="S"))
    return {"episodes": len(episodes), "frames": total}
