"""Our exports loaded by the real libraries (lerobot's LeRobotDataset, robomimic's SequenceDataset and
EnvUtils), in the loaders venv that scripts/ensure-test-tools.sh builds, so a format drift fails the suite."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tests.exports.conftest import episode_states
from tests.exports.loaders import run_check


def test_lerobot_reads_task_text_task_index_and_frames(db_session, save_episode, tmp_path: Path) -> None:  # noqa: ANN001
    from backend.exports import export_lerobot

    save_episode(5)
    save_episode(7)
    export_lerobot(db_session, "demo", tmp_path / "ds")
    got = run_check("check_lerobot.py", tmp_path / "ds")
    assert got["fps"] == 24 and got["fps_type"] == "int"
    assert got["num_episodes"] == 2 and got["num_frames"] == 12
    assert got["tasks"] == ["grasp the bottle"] * 12
    assert got["task_index"] == {"grasp the bottle": 0} and got["task_index_of_task_key"] is None
    assert got["episode_index"] == [0] * 5 + [1] * 7
    assert got["timestamp"] == pytest.approx([i / 24 for i in range(5)] + [i / 24 for i in range(7)])
    states = np.concatenate([episode_states(5)[:-1], episode_states(7)[:-1]])
    np.testing.assert_allclose(got["state"], states, rtol=0, atol=0)
    assert got["done"] == got["success"] == [i in (4, 11) for i in range(12)]
    assert set(got["stats"]) >= {"observation.state", "action", "next.reward", "next.done", "next.success",
                                 "timestamp"}
    assert got["stats_done_mean"] == [pytest.approx(2 / 12)]
    # a one-step-back window (delta_timestamps) lands on the previous frame: timestamps match the fps
    np.testing.assert_allclose(got["window_state"], states[:2], rtol=0, atol=0)
    assert got["window_pad"] == [False, False]


def test_robomimic_reads_env_type_masks_and_true_next_obs(db_session, save_episode, tmp_path: Path) -> None:  # noqa: ANN001
    from backend.exports import export_robomimic

    for steps in (3, 4, 5):
        save_episode(steps)
    export_robomimic(db_session, "demo", tmp_path / "demo.hdf5")
    got = run_check("check_robomimic.py", tmp_path / "demo.hdf5")
    assert got["env_type"] == got["gym_type"] == 2 and got["env_name"] == "dexlab/BottleGrasp-v0"
    assert got["train"]["demos"] == ["demo_0", "demo_1"] and got["valid"]["demos"] == ["demo_2"]
    assert got["train"]["len"] == 7 and got["valid"]["len"] == 5
    train_states = [episode_states(3), episode_states(4)]
    np.testing.assert_allclose(got["train"]["obs"], np.concatenate([s[:-1] for s in train_states]), atol=0)
    np.testing.assert_allclose(got["train"]["next_obs"], np.concatenate([s[1:] for s in train_states]), atol=0)
    np.testing.assert_allclose(got["valid"]["next_obs"][-1], episode_states(5)[-1], atol=0)  # the true final state
    assert got["valid"]["dones"] == [0, 0, 0, 0, 1]
