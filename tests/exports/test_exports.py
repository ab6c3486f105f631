"""LeRobot v3 and robomimic exports, and the `dexlab episodes` commands."""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pyarrow.parquet as pq
from typer.testing import CliRunner


def _save(db_session, steps: int, status: str = "complete", label: str = "success") -> int:  # noqa: ANN001
    from backend.store.episodes import save_episode

    rng = np.random.default_rng(steps)
    arrays = {"observation.state": rng.normal(size=(steps, 20)).astype(np.float32),
              "action": rng.uniform(-1, 1, (steps, 8)).astype(np.float32),
              "next.reward": rng.normal(size=steps).astype(np.float32),
              "next.done": np.arange(steps) == steps - 1, "next.success": np.arange(steps) == steps - 1,
              "timestamp": np.arange(steps) / 24.0}
    ep = save_episode(db_session, dataset="demo", task="bottle", arrays=arrays, status=status, label=label,
                      meta={"control_hz": 24.0})
    db_session.commit()
    return ep.id


def test_lerobot_v3_layout(db_session, tmp_path: Path) -> None:  # noqa: ANN001
    from backend.exports import export_lerobot

    _save(db_session, 5)
    _save(db_session, 7)
    _save(db_session, 9, status="aborted")
    _save(db_session, 4, label="discard")
    assert export_lerobot(db_session, "demo", tmp_path) == {"episodes": 2, "frames": 12}
    info = json.loads((tmp_path / "meta/info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["fps"] == 24.0 and info["total_frames"] == 12
    data = pq.read_table(tmp_path / "data/chunk-000/file-000.parquet").to_pydict()
    for key in ("observation.state", "action", "next.reward", "next.done", "next.success", "timestamp",
                "frame_index", "episode_index", "index", "task_index"):
        assert key in data and key in info["features"]
    assert data["episode_index"] == [0] * 5 + [1] * 7 and data["index"] == list(range(12))
    assert len(data["observation.state"][0]) == 20
    episodes = pq.read_table(tmp_path / "meta/episodes/chunk-000/file-000.parquet").to_pylist()
    assert [(e["dataset_from_index"], e["dataset_to_index"]) for e in episodes] == [(0, 5), (5, 12)]
    assert pq.read_table(tmp_path / "meta/tasks.parquet").to_pydict()["task"] == ["bottle"]
    assert "q99" in json.loads((tmp_path / "meta/stats.json").read_text())["action"]


def test_robomimic_layout(db_session, tmp_path: Path) -> None:  # noqa: ANN001
    from backend.exports import export_robomimic

    _save(db_session, 5)
    _save(db_session, 3, label="failure")
    export_robomimic(db_session, "demo", tmp_path / "demo.hdf5", labels=["success"])
    with h5py.File(tmp_path / "demo.hdf5") as f:
        assert list(f["data"]) == ["demo_0"] and f["data"].attrs["total"] == 5
        demo = f["data/demo_0"]
        assert demo["obs/state"].shape == (5, 20) and demo["actions"].shape == (5, 8)
        assert demo["rewards"].shape == (5,) and demo["dones"][-1] == 1


def test_episodes_commands(db_session, tmp_path: Path) -> None:  # noqa: ANN001
    from backend.cli.main import app

    episode_id = _save(db_session, 5)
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
