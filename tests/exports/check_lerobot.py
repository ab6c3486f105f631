"""Load a LeRobot v3 export with the real `lerobot` library; print what it reads back as one JSON line.

Runs in the loaders venv (Python >= 3.12), never in the project's: `python check_lerobot.py DATASET_DIR`.
"""

import json
import sys

import numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset

root = sys.argv[1]
ds = LeRobotDataset("dexlab/export", root=root)
fps = ds.meta.fps
window = LeRobotDataset("dexlab/export", root=root, delta_timestamps={"observation.state": [-1 / fps, 0.0]})
items = [ds[i] for i in range(len(ds))]
second = window[1]
report = {
    "fps": fps, "fps_type": type(fps).__name__, "num_frames": ds.num_frames, "num_episodes": ds.num_episodes,
    "tasks": [item["task"] for item in items],
    "task_index": {t: ds.meta.get_task_index(t) for t in sorted({item["task"] for item in items})},
    "task_index_of_task_key": ds.meta.get_task_index("bottle"),
    "episode_index": [int(item["episode_index"]) for item in items],
    "timestamp": [float(item["timestamp"]) for item in items],
    "state": [item["observation.state"].numpy().tolist() for item in items],
    "action": [item["action"].numpy().tolist() for item in items],
    "done": [bool(item["next.done"]) for item in items],
    "success": [bool(item["next.success"]) for item in items],
    "stats": {k: sorted(v) for k, v in ds.meta.stats.items()},
    "stats_done_mean": np.asarray(ds.meta.stats["next.done"]["mean"]).tolist(),
    "window_state": second["observation.state"].numpy().tolist(),
    "window_pad": second["observation.state_is_pad"].numpy().tolist(),
}
print(json.dumps(report))
