"""Export a dataset in the LeRobot v3 layout: data/ and meta/episodes/ parquet files, meta/info.json, stats."""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from sqlalchemy.orm import Session

from backend.exports.common import ACTION_NAMES, DEFAULT_LABELS, STATE_NAMES, exportable_episodes

CODEBASE_VERSION = "v3.0"
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
EPISODES_PATH = "meta/episodes/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)


def _features(fps: float) -> dict[str, dict]:
    scalar = {"shape": [1], "names": None}
    return {"observation.state": {"dtype": "float32", "shape": [20], "names": STATE_NAMES},
            "action": {"dtype": "float32", "shape": [8], "names": ACTION_NAMES},
            "next.reward": {"dtype": "float32", **scalar}, "next.done": {"dtype": "bool", **scalar},
            "next.success": {"dtype": "bool", **scalar}, "timestamp": {"dtype": "float32", **scalar},
            "frame_index": {"dtype": "int64", **scalar}, "episode_index": {"dtype": "int64", **scalar},
            "index": {"dtype": "int64", **scalar}, "task_index": {"dtype": "int64", **scalar}}


def _stats(values: np.ndarray) -> dict[str, list]:
    v = values.reshape(len(values), -1).astype(np.float64)
    out = {"min": v.min(0), "max": v.max(0), "mean": v.mean(0), "std": v.std(0), "count": np.array([len(v)])}
    out.update({f"q{int(q * 100):02d}": np.quantile(v, q, axis=0) for q in QUANTILES})
    return {k: np.asarray(x).tolist() for k, x in out.items()}


def _vectors(rows: np.ndarray, width: int) -> pa.Array:
    return pa.FixedSizeListArray.from_arrays(pa.array(rows.astype(np.float32).reshape(-1)), width)


def export_lerobot(session: Session, dataset: str, out_dir: Path | str,
                   labels: Iterable[str] = DEFAULT_LABELS) -> dict[str, int]:
    """Write `dataset` to `out_dir` (one data file, one episodes file); returns episode and frame counts."""
    out = Path(out_dir)
    episodes = exportable_episodes(session, dataset, labels)
    if not episodes:
        raise LookupError(f"dataset {dataset!r} has no complete episodes with labels {sorted(labels)}")
    tasks = sorted({e.task for e in episodes})
    task_index = {t: i for i, t in enumerate(tasks)}
    fps = episodes[0].control_hz
    columns: dict[str, list[np.ndarray]] = {k: [] for k in ("observation.state", "action", "next.reward",
                                                            "next.done", "next.success", "timestamp",
                                                            "frame_index", "episode_index", "index",
                                                            "task_index")}
    meta_rows, start = [], 0
    for ep_index, ep in enumerate(episodes):
        a, n = ep.arrays, len(ep.arrays["action"])
        columns["observation.state"].append(a["observation.state"])
        columns["action"].append(a["action"])
        columns["next.reward"].append(a["next.reward"].astype(np.float32))
        columns["next.done"].append(a["next.done"].astype(bool))
        columns["next.success"].append(a["next.success"].astype(bool))
        columns["timestamp"].append((np.arange(n) / fps).astype(np.float32))
        columns["frame_index"].append(np.arange(n, dtype=np.int64))
        columns["episode_index"].append(np.full(n, ep_index, dtype=np.int64))
        columns["index"].append(np.arange(start, start + n, dtype=np.int64))
        columns["task_index"].append(np.full(n, task_index[ep.task], dtype=np.int64))
        meta_rows.append({"episode_index": ep_index, "tasks": [ep.task], "length": n, "data/chunk_index": 0,
                          "data/file_index": 0, "dataset_from_index": start, "dataset_to_index": start + n,
                          "meta/episodes/chunk_index": 0, "meta/episodes/file_index": 0,
                          "dexlab/episode_id": ep.id, "dexlab/label": ep.label})
        start += n
    merged = {k: np.concatenate(v) for k, v in columns.items()}
    table = pa.table({
        "observation.state": _vectors(merged["observation.state"], 20),
        "action": _vectors(merged["action"], 8),
        **{k: pa.array(merged[k]) for k in ("next.reward", "next.done", "next.success", "timestamp", "frame_index",
                                            "episode_index", "index", "task_index")}})
    for rel, tbl in ((DATA_PATH.format(chunk_index=0, file_index=0), table),
                     (EPISODES_PATH.format(chunk_index=0, file_index=0), pa.Table.from_pylist(meta_rows)),
                     ("meta/tasks.parquet", pa.table({"task_index": list(range(len(tasks))), "task": tasks}))):
        (out / rel).parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(tbl, out / rel)
    stats = {k: _stats(merged[k]) for k in ("observation.state", "action", "next.reward", "timestamp")}
    info = {"codebase_version": CODEBASE_VERSION, "robot_type": "dexlab_arm_hand", "fps": fps,
            "features": _features(fps), "total_episodes": len(episodes), "total_frames": start,
            "total_tasks": len(tasks), "chunks_size": 1000, "data_files_size_in_mb": 100,
            "video_files_size_in_mb": 200, "data_path": DATA_PATH, "video_path": None,
            "splits": {"train": f"0:{len(episodes)}"}}
    (out / "meta/info.json").write_text(json.dumps(info, indent=2))
    (out / "meta/stats.json").write_text(json.dumps(stats, indent=2))
    return {"episodes": len(episodes), "frames": start}
