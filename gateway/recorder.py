"""One episode's recording: control-rate steps and raw hand frames, committed in one transaction."""

from __future__ import annotations

from dataclasses import dataclass, field
from datetime import datetime
from typing import Any

import numpy as np

from gateway.joints import NUM_JOINTS

SIDES = ("left", "right")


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
    _frames: dict[str, list] = field(default_factory=lambda: {k: [] for k in (
        "seq", "t_client_ns", "t_server_ns", "stale", "head", "head_present")})
    _hands: dict[str, dict[str, list]] = field(default_factory=lambda: {
        s: {"joints": [], "flags": [], "present": []} for s in SIDES})
    _steps: dict[str, list] = field(default_factory=dict)
    sim_success: bool | None = None

    @property
    def num_frames(self) -> int:
        return len(self._frames["seq"])

    @property
    def num_steps(self) -> int:
        return len(self._steps.get("action", []))

    def add_frame(self, seq: int, t_client_ns: int, t_server_ns: int, hands: dict[str, tuple[np.ndarray, np.ndarray]],
                  head: np.ndarray | None, stale: bool) -> None:
        """Record one validated hand frame (rows already canonical and in the base frame)."""
        f = self._frames
        f["seq"].append(seq)
        f["t_client_ns"].append(t_client_ns)
        f["t_server_ns"].append(t_server_ns)
        f["stale"].append(stale)
        f["head"].append(head if head is not None else np.zeros(7))
        f["head_present"].append(head is not None)
        for side in SIDES:
            rows, flags = hands.get(side, (None, None))
            h = self._hands[side]
            h["present"].append(rows is not None)
            h["joints"].append(rows if rows is not None else np.zeros((NUM_JOINTS, 8)))
            h["flags"].append(flags if flags is not None else np.zeros(NUM_JOINTS, dtype=np.int64))

    def add_step(self, *, state: np.ndarray, action: np.ndarray, reward: float, done: bool,
                 info: dict[str, Any], t_server_ns: int, timestamp: float, extra_events: dict[str, bool]) -> None:
        """Record one control step: the state before it, the action applied, reward terms and events."""
        values: dict[str, Any] = {"observation.state": np.asarray(state, dtype=np.float32),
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
        dtypes = {"observation.state": np.float32, "action": np.float32, "next.reward": np.float32,
                  "timestamp": np.float64, "step.t_server_ns": np.int64}
        for key, values in self._steps.items():
            dtype = dtypes.get(key, bool if key.startswith(("event.", "next.d", "next.s")) else np.float32)
            out[key] = np.asarray(values, dtype=dtype)
        f = self._frames
        n = self.num_frames
        out["hand.seq"] = np.asarray(f["seq"], dtype=np.int64)
        out["hand.t_client_ns"] = np.asarray(f["t_client_ns"], dtype=np.int64)
        out["hand.t_server_ns"] = np.asarray(f["t_server_ns"], dtype=np.int64)
        out["hand.stale"] = np.asarray(f["stale"], dtype=bool)
        if any(f["head_present"]):
            out["hand.head"] = np.asarray(f["head"], dtype=np.float32).reshape(n, 7)
            out["hand.head_present"] = np.asarray(f["head_present"], dtype=bool)
        for side, h in self._hands.items():
            out[f"hand.{side}.joints"] = np.asarray(h["joints"], dtype=np.float32).reshape(n, NUM_JOINTS, 8)
            out[f"hand.{side}.flags"] = np.asarray(h["flags"], dtype=np.int32).reshape(n, NUM_JOINTS)
            out[f"hand.{side}.present"] = np.asarray(h["present"], dtype=bool)
        return out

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
