"""One episode's recording: control-rate steps and raw hand frames, committed in one transaction."""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from datetime import datetime
from functools import cache
from typing import Any

import numpy as np

from gateway.frames import Calibration, to_base
from gateway.joints import NUM_JOINTS

SIDES = ("left", "right")


@cache
def _saver() -> ThreadPoolExecutor:
    """The process's one saver thread: saves commit in the order episodes end (per connection too), and at
    most one thread competes with the event loop for the GIL however many episodes end at once."""
    return ThreadPoolExecutor(max_workers=1, thread_name_prefix="episode-saver")


async def run_in_saver(fn: Callable[..., Any], *args: Any) -> Any:
    """`fn(*args)` on the saver thread."""
    return await asyncio.get_running_loop().run_in_executor(_saver(), fn, *args)


class _Column:
    """Rows appended into fixed-size zeroed chunks: growing allocates one chunk and copies nothing.

    (A doubling array copied every stored row at 1,024, 2,048, ... frames, and since headsets that start
    together reach those counts together, the copies stalled every connection at once.)
    """

    CHUNK_ROWS = 256

    def __init__(self, shape: tuple[int, ...], dtype: type) -> None:
        self.shape, self.dtype = shape, dtype
        self.chunks: list[np.ndarray] = []
        self.n = 0

    def row(self) -> np.ndarray:
        """A new zeroed row to write into (a view into the current chunk)."""
        i = self.n % self.CHUNK_ROWS
        if i == 0:
            self.chunks.append(np.zeros((self.CHUNK_ROWS, *self.shape), dtype=self.dtype))
        self.n += 1
        return self.chunks[-1][i]

    def array(self) -> np.ndarray:
        """Every row appended, as one new array."""
        if not self.chunks:
            return np.zeros((0, *self.shape), dtype=self.dtype)
        return np.concatenate(self.chunks)[: self.n]


_SCALARS = ("seq", "t_client_ns", "t_server_ns", "stale", "head_present", "left_present", "right_present")


def _frame_columns() -> dict[str, _Column]:
    """Per frame: one int64 row of scalars, both hands' raw rows and flags, the head pose."""
    return {"scalars": _Column((len(_SCALARS),), np.int64), "joints": _Column((2, NUM_JOINTS, 8), np.float64),
            "flags": _Column((2, NUM_JOINTS), np.int32), "head": _Column((8,), np.float64)}


@dataclass
class EpisodeRecorder:
    """Collects arrays in memory; `save` writes the episode and all its arrays at once."""

    dataset: str
    task: str
    notes: str = ""
    operator: str = ""
    meta: dict[str, Any] = field(default_factory=dict)
    label: str = "unlabelled"
    started_at: datetime | None = None
    sim_success: bool | None = None
    frame: str = "openxr"
    calibration: Calibration = field(default_factory=Calibration.default)
    _frames: dict[str, _Column] = field(default_factory=_frame_columns)
    _steps: dict[str, list] = field(default_factory=dict)

    @property
    def num_frames(self) -> int:
        return self._frames["scalars"].n

    @property
    def num_steps(self) -> int:
        return len(self._steps.get("action", []))

    def add_frame(self, seq: int, t_client_ns: int, t_server_ns: int, hands: dict[str, tuple[np.ndarray, np.ndarray]],
                  head: np.ndarray | None, stale: bool) -> None:
        """Record one validated frame: canonical-order rows in the client frame (converted once, at save)."""
        f = self._frames
        left, right = hands.get("left"), hands.get("right")
        f["scalars"].row()[:] = (seq, t_client_ns, t_server_ns, stale, head is not None, left is not None,
                                 right is not None)
        joints, flags, head_row = f["joints"].row(), f["flags"].row(), f["head"].row()
        if left is not None:
            joints[0], flags[0] = left
        if right is not None:
            joints[1], flags[1] = right
        if head is not None:
            head_row[:] = head

    def add_step(self, *, state: np.ndarray, next_state: np.ndarray, action: np.ndarray, reward: float,
                 done: bool, info: dict[str, Any], t_server_ns: int, timestamp: float,
                 extra_events: dict[str, bool]) -> None:
        """Record one control step: the states before and after it, the action applied, reward terms and events."""
        values: dict[str, Any] = {"observation.state": np.asarray(state, dtype=np.float32),
                                  "next.observation.state": np.asarray(next_state, dtype=np.float32),
                                  "action": np.asarray(action, dtype=np.float32), "next.reward": reward,
                                  "next.done": done, "next.success": bool(info.get("success", False)),
                                  "timestamp": timestamp, "step.t_server_ns": t_server_ns}
        for key, value in info.items():
            if key.startswith("reward/"):
                values["reward." + key[7:]] = float(value)
            elif isinstance(value, bool | np.bool_) and key != "is_success":
                values["event." + key] = bool(value)
        values.update({"event." + k: v for k, v in extra_events.items()})
        for key, value in values.items():
            self._steps.setdefault(key, []).append(value)
        if info.get("success"):
            self.sim_success = True

    def arrays(self) -> dict[str, np.ndarray]:
        """Every array under its docs/CONTRACTS.md name."""
        out: dict[str, np.ndarray] = {}
        dtypes = {"observation.state": np.float32, "next.observation.state": np.float32, "action": np.float32,
                  "next.reward": np.float32, "timestamp": np.float64, "step.t_server_ns": np.int64}
        for key, values in self._steps.items():
            dtype = dtypes.get(key, bool if key.startswith(("event.", "next.d", "next.s")) else np.float32)
            out[key] = np.asarray(values, dtype=dtype)
        f = self._frames
        scalars = f["scalars"].array()
        frames = {f"hand.{name}": scalars[:, i] for i, name in enumerate(_SCALARS[:3])}
        frames["hand.stale"] = scalars[:, 3].astype(bool)
        joints = to_base(self.frame, f["joints"].array(), self.calibration)
        flags = f["flags"].array()
        for k, side in enumerate(SIDES):
            present = scalars[:, 5 + k].astype(bool)
            rows = joints[:, k]
            rows[:, :, 3:7] /= np.maximum(np.linalg.norm(rows[:, :, 3:7], axis=-1, keepdims=True), 1e-12)
            rows[~present] = 0.0
            frames[f"hand.{side}.joints"] = rows.astype(np.float32)
            frames[f"hand.{side}.flags"] = flags[:, k]
            frames[f"hand.{side}.present"] = present
        if scalars[:, 4].any():
            head = to_base(self.frame, f["head"].array(), self.calibration)[:, :7]
            head[:, 3:7] /= np.maximum(np.linalg.norm(head[:, 3:7], axis=-1, keepdims=True), 1e-12)
            frames["hand.head"] = head.astype(np.float32)
            frames["hand.head_present"] = scalars[:, 4].astype(bool)
        return {**out, **frames}

    def save(self, status: str) -> tuple[int, int, int]:
        """Commit the episode in one transaction; returns (episode id, steps, hand frames).

        Retried once when another connection created the same new dataset concurrently.
        """
        from sqlalchemy.exc import IntegrityError

        from backend.db.engine import session_scope
        from backend.store.episodes import save_episode

        arrays = self.arrays()
        for attempt in range(2):
            try:
                with session_scope() as session:
                    episode = save_episode(
                        session, dataset=self.dataset, task=self.task, arrays=arrays, status=status,
                        label=self.label, operator=self.operator, source="gateway", notes=self.notes, meta=self.meta,
                        sim_success=bool(self.sim_success) if self.num_steps else None, started_at=self.started_at)
                    return episode.id, self.num_steps, self.num_frames
            except IntegrityError:
                if attempt:
                    raise
        raise AssertionError("unreachable")
