"""Load a robomimic export with the real `robomimic` library; print what it reads back as one JSON line.

Runs in the loaders venv, never in the project's: `python check_robomimic.py FILE.hdf5`.
"""

import json
import sys

import robomimic.envs.env_base as EB
import robomimic.utils.env_utils as EnvUtils
import robomimic.utils.file_utils as FileUtils
import robomimic.utils.obs_utils as ObsUtils
from robomimic.utils.dataset import SequenceDataset

path = sys.argv[1]
ObsUtils.initialize_obs_utils_with_obs_specs({"obs": {"low_dim": ["state"]}})
env_meta = FileUtils.get_env_metadata_from_dataset(path)


def load(split: str) -> SequenceDataset:
    return SequenceDataset(hdf5_path=path, obs_keys=("state",), dataset_keys=("actions", "rewards", "dones"),
                           load_next_obs=True, hdf5_cache_mode="all", filter_by_attribute=split)


report = {"env_type": EnvUtils.get_env_type(env_meta=env_meta), "gym_type": EB.EnvType.GYM_TYPE,
          "env_name": env_meta["env_name"]}
for split in ("train", "valid"):
    ds = load(split)
    items = [ds[i] for i in range(len(ds))]
    report[split] = {"demos": list(ds.demos), "len": len(ds),
                     "obs": [item["obs"]["state"][0].tolist() for item in items],
                     "next_obs": [item["next_obs"]["state"][0].tolist() for item in items],
                     "dones": [float(item["dones"][0]) for item in items]}
print(json.dumps(report))
