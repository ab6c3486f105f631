"""Load our exports with the real `lerobot` and `robomimic` libraries; print what they read back as one JSON line.

Runs in the loaders venv (Python >= 3.12), never in the project's (one process: torch is imported once):
`python check_loaders.py LEROBOT_DIR ROBOMIMIC_FILE`.
"""

import json
import sys

import numpy as np


def lerobot(root: str) -> dict:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ds = LeRobotDataset("dexlab/export", root=root)
    fps = ds.meta.fps
    window = LeRobotDataset("dexlab/export", root=root, delta_timestamps={"observation.state": [-1 / fps, 0.0]})
    items = [ds[i] for i in range(len(ds))]
    second = window[1]
    return {
        "fps": fps, "fps_type": type(fps).__name__, "num_frames": ds.num_frames, "num_episodes": ds.num_episodes,
        "tasks": [item["task"] for item in items],
        "task_index": {t: ds.meta.get_task_index(t) for t in sorted({item["task"] for item in items})},
        "task_index_of_task_key": ds.meta.get_task_index("bottle"),
        "episode_index": [int(item["episode_index"]) for item in items],
        "timestamp": [float(item["timestamp"]) for item in items],
        "state": [item["observation.state"].numpy().tolist() for item in items],
        "done": [bool(item["next.done"]) for item in items],
        "success": [bool(item["next.success"]) for item in items],
        "stats": sorted(ds.meta.stats),
        "stats_done_mean": np.asarray(ds.meta.stats["next.done"]["mean"]).tolist(),
        "window_state": second["observation.state"].numpy().tolist(),
        "window_pad": second["observation.state_is_pad"].numpy().tolist(),
    }


def robomimic(path: str) -> dict:
    import robomimic.envs.env_base as EB
    import robomimic.utils.env_utils as EnvUtils
    import robomimic.utils.file_utils as FileUtils
    import robomimic.utils.obs_utils as ObsUtils
    from robomimic.utils.dataset import SequenceDataset

    ObsUtils.initialize_obs_utils_with_obs_specs({"obs": {"low_dim": ["state"]}})
    env_meta = FileUtils.get_env_metadata_from_dataset(path)
    report = {"env_type": EnvUtils.get_env_type(env_meta=env_meta), "gym_type": EB.EnvType.GYM_TYPE,
              "env_name": env_meta["env_name"]}
    for split in ("train", "valid"):
        ds = SequenceDataset(hdf5_path=path, obs_keys=("state",), dataset_keys=("actions", "rewards", "dones"),
                             load_next_obs=True, hdf5_cache_mode="all", filter_by_attribute=split)
        items = [ds[i] for i in range(len(ds))]
        report[split] = {"demos": list(ds.demos), "len": len(ds),
                         "obs": [item["obs"]["state"][0].tolist() for item in items],
                         "next_obs": [item["next_obs"]["state"][0].tolist() for item in items],
                         "dones": [float(item["dones"][0]) for item in items]}
    return report


print(json.dumps({"lerobot": lerobot(sys.argv[1]), "robomimic": robomimic(sys.argv[2])}))
