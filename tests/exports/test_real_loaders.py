"""Our exports loaded by the real libraries (lerobot's LeRobotDataset, robomimic's SequenceDataset and
EnvUtils), in the loaders venv that scripts/ensure-test-tools.sh builds, so a format drift fails the suite.

One test and one loader process for both formats: starting that process (torch, lerobot) is most of the cost.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.exports.conftest import episode_states
from tests.exports.loaders import run_check


def test_real_loaders_read_task_text_env_type_masks_and_true_next_obs(db_session, save_episode,  # noqa: ANN001
                                                                      tmp_path: Path) -> None:
    from backend.exports import export_lerobot, export_robomimic

    for steps in (5, 7):
        save_episode(steps)
    export_lerobot(db_session, "demo", tmp_path / "ds")
    save_episode(3)
    export_robomimic(db_session, "demo", tmp_path / "demo.hdf5")
    got = run_check("check_loaders.py", tmp_path / "ds", tmp_path / "demo.hdf5")

    lerobot = got["lerobot"]
    assert lerobot["fps"] == 24 and lerobot["fps_type"] == "int"
    assert lerobot["num_episodes"] == 2 and lerobot["num_frames"] == 12
    assert lerobot["tasks"] == ["grasp the bottle"] * 12
    assert lerobot["task_index"] == {"grasp the bottle": 0} and lerobot["task_index_of_task_key"] is None
    assert lerobot["episode_index"] == [0] * 5 + [1] * 7
    assert lerobot["timestamp"] == pytest.approx([i / 24 for i in range(5)] + [i / 24 for i in range(7)])
    states = np.concatenate([episode_states(5)[:-1], episode_states(7)[:-1]])
    np.testing.assert_allclose(lerobot["state"], states, rtol=0, atol=0)
    assert lerobot["done"] == lerobot["success"] == [i in (4, 11) for i in range(12)]
    assert set(lerobot["stats"]) >= {"observation.state", "action", "next.reward", "next.done", "next.success",
                                     "timestamp"}
    assert lerobot["stats_done_mean"] == [pytest.approx(2 / 12)]
    # a one-step-back window (delta_timestamps) lands on the previous frame: timestamps match the fps
    np.testing.assert_allclose(lerobot["window_state"], states[:2], rtol=0, atol=0)
    assert lerobot["window_pad"] == [False, False]

    robomimic = got["robomimic"]  # demos 5, 7 and 3 steps long; the newest validates
    assert robomimic["env_type"] == robomimic["gym_type"] == 2 and robomimic["env_name"] == "dexlab/BottleGrasp-v0"
    assert robomimic["train"]["demos"] == ["demo_0", "demo_1"] and robomimic["valid"]["demos"] == ["demo_2"]
    assert robomimic["train"]["len"] == 12 and robomimic["valid"]["len"] == 3
    train_states = [episode_states(5), episode_states(7)]
    np.testing.assert_allclose(robomimic["train"]["obs"], np.concatenate([s[:-1] for s in train_states]), atol=0)
    np.testing.assert_allclose(robomimic["train"]["next_obs"], np.concatenate([s[1:] for s in train_states]), atol=0)
    np.testing.assert_allclose(robomimic["valid"]["next_obs"][-1], episode_states(3)[-1], atol=0)  # true final
    assert robomimic["valid"]["dones"] == [0, 0, 1]
