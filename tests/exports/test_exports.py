"""LeRobot v3 and robomimic exports as files (read back with pyarrow and h5py), and `dexlab episodes`."""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from tests.exports.conftest import episode_states

FEATURES = ("observation.state", "action", "next.reward", "next.done", "next.success", "timestamp", "frame_index",
            "episode_index", "index", "task_index")


def test_lerobot_v3_layout(db_session, save_episode, tmp_path: Path) -> None:  # noqa: ANN001
    from backend.exports import export_lerobot

    save_episode(5)
    save_episode(7)
    save_episode(9, status="aborted")
    save_episode(4, label="discard")
    assert export_lerobot(db_session, "demo", tmp_path) == {"episodes": 2, "frames": 12}
    info = json.loads((tmp_path / "meta/info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["total_frames"] == 12
    assert info["fps"] == 24 and isinstance(info["fps"], int)
    data = pq.read_table(tmp_path / "data/chunk-000/file-000.parquet").to_pydict()
    assert list(data) == list(FEATURES) == list(info["features"])
    assert data["episode_index"] == [0] * 5 + [1] * 7 and data["index"] == list(range(12))
    assert data["timestamp"] == pytest.approx([i / 24 for i in range(5)] + [i / 24 for i in range(7)])
    assert len(data["observation.state"][0]) == 20
    episodes = pq.read_table(tmp_path / "meta/episodes/chunk-000/file-000.parquet").to_pylist()
    assert [(e["dataset_from_index"], e["dataset_to_index"]) for e in episodes] == [(0, 5), (5, 12)]
    assert [e["tasks"] for e in episodes] == [["grasp the bottle"]] * 2


def test_lerobot_tasks_are_instructions_indexed_by_their_text(db_session, save_episode, tmp_path: Path) -> None:  # noqa: ANN001
    from backend.exports import export_lerobot

    save_episode(5, task="drill")
    save_episode(6, task="ball")
    export_lerobot(db_session, "demo", tmp_path)
    tasks = pq.read_table(tmp_path / "meta/tasks.parquet")
    assert tasks.to_pydict() == {"task_index": [0, 1], "task": ["grasp the deformable ball", "grasp the drill"]}
    assert json.loads(tasks.schema.metadata[b"pandas"])["index_columns"] == ["task"]  # pandas reads it as the index
    data = pq.read_table(tmp_path / "data/chunk-000/file-000.parquet").to_pydict()
    assert data["task_index"] == [1] * 5 + [0] * 6


def test_lerobot_stats_cover_every_feature_and_every_episode(db_session, save_episode, tmp_path: Path) -> None:  # noqa: ANN001
    from backend.exports import export_lerobot

    save_episode(5)
    save_episode(8)
    export_lerobot(db_session, "demo", tmp_path)
    stats = json.loads((tmp_path / "meta/stats.json").read_text())
    assert sorted(stats) == sorted(FEATURES)
    for feature in stats.values():
        assert sorted(feature) == ["count", "max", "mean", "min", "q01", "q10", "q50", "q90", "q99", "std"]
    assert stats["next.done"]["mean"] == [pytest.approx(2 / 13)] and stats["next.success"]["count"] == [13]
    episodes = pq.read_table(tmp_path / "meta/episodes/chunk-000/file-000.parquet").to_pylist()
    for ep, steps in zip(episodes, (5, 8), strict=True):
        assert {f"stats/{f}/{s}" for f in FEATURES for s in stats[f]} <= set(ep)
        assert ep["stats/observation.state/mean"] == pytest.approx(episode_states(steps)[:-1].mean(0), abs=1e-6)
        assert ep["stats/next.done/mean"] == [pytest.approx(1 / steps)] and ep["stats/index/count"] == [steps]


def test_lerobot_timestamps_follow_the_episodes_rate(db_session, save_episode, tmp_path: Path) -> None:  # noqa: ANN001
    from backend.exports import export_lerobot

    save_episode(4, control_hz=30.0)
    export_lerobot(db_session, "demo", tmp_path / "a")
    assert json.loads((tmp_path / "a/meta/info.json").read_text())["fps"] == 30
    data = pq.read_table(tmp_path / "a/data/chunk-000/file-000.parquet").to_pydict()
    assert data["timestamp"] == pytest.approx([0, 1 / 30, 2 / 30, 3 / 30])
    save_episode(5, control_hz=24.0)
    with pytest.raises(ValueError, match="one integer fps"):
        export_lerobot(db_session, "demo", tmp_path / "b")


def test_robomimic_layout(db_session, save_episode, tmp_path: Path) -> None:  # noqa: ANN001
    from backend.exports import export_robomimic

    save_episode(5)
    save_episode(3, label="failure")
    save_episode(4)
    export_robomimic(db_session, "demo", tmp_path / "demo.hdf5", labels=["success"])
    with h5py.File(tmp_path / "demo.hdf5") as f:
        assert list(f["data"]) == ["demo_0", "demo_1"] and f["data"].attrs["total"] == 9
        demo = f["data/demo_0"]
        assert demo["obs/state"].shape == (5, 20) and demo["actions"].shape == (5, 8)
        assert demo["rewards"].shape == (5,) and demo["dones"][-1] == 1
        np.testing.assert_array_equal(demo["next_obs/state"][:], episode_states(5)[1:])  # the true final state
        env_args = json.loads(f["data"].attrs["env_args"])
        assert env_args == {"env_name": "dexlab/BottleGrasp-v0", "type": 2, "env_kwargs": {"task": "bottle"}}
        assert f["mask/train"][:].tolist() == [b"demo_0"] and f["mask/valid"][:].tolist() == [b"demo_1"]


def test_robomimic_masks_hold_out_one_demo_in_ten(db_session, save_episode, tmp_path: Path) -> None:  # noqa: ANN001
    from backend.exports import export_robomimic

    for steps in range(2, 14):
        save_episode(steps)
    export_robomimic(db_session, "demo", tmp_path / "demo.hdf5")
    with h5py.File(tmp_path / "demo.hdf5") as f:
        train, valid = ({n.decode() for n in f[f"mask/{k}"][:]} for k in ("train", "valid"))
    assert valid == {"demo_1", "demo_11"} and train | valid == {f"demo_{i}" for i in range(12)} and not train & valid


def test_robomimic_episode_recorded_without_next_states_repeats_its_last(db_session, save_episode,  # noqa: ANN001
                                                                          tmp_path: Path) -> None:
    from backend.exports import export_robomimic

    save_episode(4, next_states=False)
    export_robomimic(db_session, "demo", tmp_path / "old.hdf5")
    with h5py.File(tmp_path / "old.hdf5") as f:
        next_obs, obs = f["data/demo_0/next_obs/state"][:], f["data/demo_0/obs/state"][:]
        assert f["mask/train"][:].tolist() == [b"demo_0"] and f["mask/valid"].shape == (0,)
    np.testing.assert_array_equal(next_obs, np.concatenate([obs[1:], obs[-1:]]))


def test_robomimic_refuses_a_dataset_of_several_tasks(db_session, save_episode, tmp_path: Path) -> None:  # noqa: ANN001
    from backend.exports import export_robomimic

    save_episode(4)
    save_episode(5, task="drill")
    with pytest.raises(ValueError, match="one environment"):
        export_robomimic(db_session, "demo", tmp_path / "x.hdf5")


def test_export_gym_ids_are_the_ones_the_sim_registers() -> None:
    import worker.sim
    from backend.exports.common import GYM_IDS

    assert GYM_IDS == worker.sim.ENV_IDS


def test_expert_episodes_store_the_true_final_state() -> None:
    from worker.jobs.expert_dataset import rollout_expert

    arrays, _ = rollout_expert("bottle", seed=0)
    states, nxt = arrays["observation.state"], arrays["next.observation.state"]
    assert nxt.shape == states.shape and (nxt[:-1] == states[1:]).all() and (nxt[-1] != states[-1]).any()


def test_episodes_commands(db_session, save_episode, tmp_path: Path) -> None:  # noqa: ANN001
    from backend.cli.main import app

    episode_id = save_episode(5)
    runner = CliRunner()
    listed = runner.invoke(app, ["episodes", "list", "--dataset", "demo", "--json"])
    assert listed.exit_code == 0 and json.loads(listed.stdout)[0]["id"] == episode_id
    shown = runner.invoke(app, ["episodes", "show", str(episode_id), "--json"])
    assert json.loads(shown.stdout)["arrays"]["action"]["shape"] == [5, 8]
    out = runner.invoke(app, ["episodes", "export", "--dataset", "demo", "--format", "robomimic",
                              "--out", str(tmp_path / "x.hdf5")])
    assert out.exit_code == 0 and "exported 1 episodes" in out.stdout
    missing = runner.invoke(app, ["episodes", "export", "--dataset", "nope", "--out", str(tmp_path / "y")])
    assert missing.exit_code == 1
    save_episode(6, control_hz=30.0)
    mixed = runner.invoke(app, ["episodes", "export", "--dataset", "demo", "--out", str(tmp_path / "z")])
    assert mixed.exit_code == 1 and "one integer fps" in mixed.stderr
