"""Export a dataset in the LeRobot v3 layout: data/ and meta/episodes/ parquet files, meta/info.json, stats."""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from sqlalchemy.orm import Session

from backend.exports.common import (
    ACTION_NAMES,
    DEFAULT_LABELS,
    STATE_NAMES,
    ExportEpisode,
    exportable_episodes,
    instruction,
)

CODEBASE_VERSION = "v3.0"
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
EPISODES_PATH = "meta/episodes/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)
_SCALAR = {"shape": [1], "names": None}
FEATURES: dict[str, dict] = {
    "observation.state": {"dtype": "float32", "shape": [20], "names": STATE_NAMES},
    "action": {"dtype": "float32", "shape": [8], "names": ACTION_NAMES},
    "next.reward": {"dtype": "float32", **_SCALAR}, "next.done": {"dtype": "bool", **_SCALAR},
    "next.success": {"dtype": "bool", **_SCALAR}, "timestamp": {"dtype": "float32", **_SCALAR},
    "frame_index": {"dtype": "int64", **_SCALAR}, "episode_index": {"dtype": "int64", **_SCALAR},
    "index": {"dtype": "int64", **_SCALAR}, "task_index": {"dtype": "int64", **_SCALAR}}
"""Every column of the data files, in order, as meta/info.json declares them."""


def _stats(values: np.ndarray) -> dict[str, list]:
    """LeRobot's per-feature statistics (min, max, mean, std, count, quantiles) over the first axis."""
    v = values.reshape(len(values), -1).astype(np.float64)
    out = {"min": v.min(0), "max": v.max(0), "mean": v.mean(0), "std": v.std(0), "count": np.array([len(v)])}
    out.update({f"q{int(q * 100):02d}": np.quantile(v, q, axis=0) for q in QUANTILES})
    return {k: np.asarray(x).tolist() for k, x in out.items()}


def _fps(episodes: list[ExportEpisode]) -> int:
    """The one integer frame rate LeRobot stores; episodes at other or fractional rates cannot share it."""
    rates = sorted({ep.control_hz for ep in episodes})
    if len(rates) > 1 or rates[0] != int(rates[0]):
        raise ValueError(f"a LeRobot dataset has one integer fps; these episodes ran at {rates} Hz "
                         "(keep episodes of different control rates in separate datasets)")
    return int(rates[0])


def _columns(ep: ExportEpisode, ep_index: int, start: int, task_index: int) -> dict[str, np.ndarray]:
    """One episode's data columns, named and typed as `FEATURES` declares them."""
    a, n = ep.arrays, len(ep.arrays["action"])
    return {"observation.state": a["observation.state"].astype(np.float32),
            "action": a["action"].astype(np.float32), "next.reward": a["next.reward"].astype(np.float32),
            "next.done": a["next.done"].astype(bool), "next.success": a["next.success"].astype(bool),
            "timestamp": (np.arange(n) / ep.control_hz).astype(np.float32),
            "frame_index": np.arange(n, dtype=np.int64), "episode_index": np.full(n, ep_index, dtype=np.int64),
            "index": np.arange(start, start + n, dtype=np.int64),
            "task_index": np.full(n, task_index, dtype=np.int64)}


def _arrow(name: str, values: np.ndarray) -> pa.Array:
    if values.ndim == 1:
        return pa.array(values)
    return pa.FixedSizeListArray.from_arrays(pa.array(values.reshape(-1)), FEATURES[name]["shape"][0])


def _tasks_table(tasks: list[str]) -> pa.Table:
    """meta/tasks.parquet: `task_index` with the task text as the (pandas) index, as LeRobot reads it."""
    pandas_meta = {"index_columns": ["task"],
                   "column_indexes": [{"name": None, "field_name": None, "pandas_type": "unicode",
                                       "numpy_type": "object", "metadata": {"encoding": "UTF-8"}}],
                   "columns": [{"name": "task_index", "field_name": "task_index", "pandas_type": "int64",
                                "numpy_type": "int64", "metadata": None},
                               {"name": "task", "field_name": "task", "pandas_type": "unicode",
                                "numpy_type": "object", "metadata": None}],
                   "creator": {"library": "pyarrow", "version": pa.__version__}, "pandas_version": "2.2.3"}
    table = pa.table({"task_index": pa.array(range(len(tasks)), pa.int64()), "task": pa.array(tasks, pa.string())})
    return table.replace_schema_metadata({"pandas": json.dumps(pandas_meta)})


def export_lerobot(session: Session, dataset: str, out_dir: Path | str,
                   labels: Iterable[str] = DEFAULT_LABELS) -> dict[str, int]:
    """Write `dataset` to `out_dir` (one data file, one episodes file); returns episode and frame counts.

    Each episode's task is written as its instruction ("grasp the bottle"), the text `ds[i]["task"]` gives.
    """
    out = Path(out_dir)
    episodes = exportable_episodes(session, dataset, labels)
    fps = _fps(episodes)
    tasks = sorted({instruction(e.task) for e in episodes})
    task_index = {t: i for i, t in enumerate(tasks)}
    parts: list[dict[str, np.ndarray]] = []
    meta_rows, start = [], 0
    for ep_index, ep in enumerate(episodes):
        task = instruction(ep.task)
        columns = _columns(ep, ep_index, start, task_index[task])
        n = len(columns["index"])
        parts.append(columns)
        meta_rows.append({"episode_index": ep_index, "tasks": [task], "length": n, "data/chunk_index": 0,
                          "data/file_index": 0, "dataset_from_index": start, "dataset_to_index": start + n,
                          "meta/episodes/chunk_index": 0, "meta/episodes/file_index": 0,
                          "dexlab/episode_id": ep.id, "dexlab/label": ep.label,
                          **{f"stats/{k}/{s}": v for k in FEATURES for s, v in _stats(columns[k]).items()}})
        start += n
    merged = {k: np.concatenate([p[k] for p in parts]) for k in FEATURES}
    table = pa.table({k: _arrow(k, merged[k]) for k in FEATURES})
    for rel, tbl in ((DATA_PATH.format(chunk_index=0, file_index=0), table),
                     (EPISODES_PATH.format(chunk_index=0, file_index=0), pa.Table.from_pylist(meta_rows)),
                     ("meta/tasks.parquet", _tasks_table(tasks))):
        (out / rel).parent.mkdir(parents=True, exist_ok=True)
        pq.write_table(tbl, out / rel)
    info = {"codebase_version": CODEBASE_VERSION, "robot_type": "dexlab_arm_hand", "fps": fps,
            "features": FEATURES, "total_episodes": len(episodes), "total_frames": start,
            "total_tasks": len(tasks), "chunks_size": 1000, "data_files_size_in_mb": 100,
            "video_files_size_in_mb": 200, "data_path": DATA_PATH, "video_path": None,
            "splits": {"train": f"0:{len(episodes)}"}}
    (out / "meta/info.json").write_text(json.dumps(info, indent=2))
    (out / "meta/stats.json").write_text(json.dumps({k: _stats(merged[k]) for k in FEATURES}, indent=2))
    return {"episodes": len(episodes), "frames": start}
