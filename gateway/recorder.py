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


_SCALARS = ("seq", "t_client_ns", "t_server_ns", "stale", "head_present", "left_present", "right_present")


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
    # per frame: its scalars, and references to the arrays the frame was decoded into (no copy; stacked at save)
    _scalars: list[tuple[int, ...]] = field(default_factory=list)
    _hands: tuple[list, list] = field(default_factory=lambda: ([], []))  # (rows, flags) or None, per side
    _heads: list[np.ndarray | None] = field(default_factory=list)
    _steps: dict[str, list] = field(default_factory=dict)

    @property
    def num_frames(self) -> int:
        return len(self._scalars)

    @property
    def num_steps(self) -> int:
        return len(self._steps.get("action", []))

    def add_frame(self, seq: int, t_client_ns: int, t_server_ns: int, hands: dict[str, tuple[np.ndarray, np.ndarray]],
                  head: np.ndarray | None, stale: bool) -> None:
        """Record one validated frame: canonical-order rows in the client frame (converted once, at save).

        The frame's arrays are kept by reference (the decoder made them for this frame alone): recording
        is three list appends, and nothing stored is ever copied or moved until the save.
        """
        left, right = hands.get("left"), hands.get("right")
        self._scalars.append((seq, t_client_ns, t_server_ns, stale, head is not None, left is not None,
                              right is not None))
        self._hands[0].append(left)
        self._hands[1].append(right)
        self._heads.append(head)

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
        n = self.num_frames
        scalars = np.array(self._scalars, dtype=np.int64).reshape(n, len(_SCALARS))
        frames = {f"hand.{name}": scalars[:, i] for i, name in enumerate(_SCALARS[:3])}
        frames["hand.stale"] = scalars[:, 3].astype(bool)
        raw, flags = np.zeros((n, 2, NUM_JOINTS, 8)), np.zeros((n, 2, NUM_JOINTS), dtype=np.int32)
        for k, recorded in enumerate(self._hands):
            present = scalars[:, 5 + k].astype(bool)
            if present.any():
                raw[present, k] = np.stack([hand[0] for hand in recorded if hand is not None])
                flags[present, k] = np.stack([hand[1] for hand in recorded if hand is not None])
        joints = to_base(self.frame, raw, self.calibration)
        for k, side in enumerate(SIDES):
            present = scalars[:, 5 + k].astype(bool)
            rows = joints[:, k]
            rows[:, :, 3:7] /= np.maximum(np.linalg.norm(rows[:, :, 3:7], axis=-1, keepdims=True), 1e-12)
            rows[~present] = 0.0
            frames[f"hand.{side}.joints"] = rows.astype(np.float32)
            frames[f"hand.{side}.flags"] = flags[:, k]
            frames[f"hand.{side}.present"] = present
        if scalars[:, 4].any():
            heads = np.zeros((n, 8))
            heads[scalars[:, 4].astype(bool)] = np.stack([h for h in self._heads if h is not None])
            head = to_base(self.frame, heads, self.calibration)[:, :7]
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
