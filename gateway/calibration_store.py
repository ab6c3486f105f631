"""Calibrations remembered per device (`calibrate {use_stored: true}`), in one JSON file under data_dir.

Several gateway worker processes may share the file: updates take an exclusive `flock` on a lock file
next to it, and each process writes its own temporary file before the atomic rename.
"""

from __future__ import annotations

import fcntl
import json
import os
import threading
from pathlib import Path

from gateway.frames import Calibration


class CalibrationStore:
    """Device name -> headset-to-robot-base transform, written atomically."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._lock = threading.Lock()

    def _read(self) -> dict[str, dict]:
        try:
            return json.loads(self.path.read_text())
        except (FileNotFoundError, json.JSONDecodeError):
            return {}

    def load(self, device: str) -> Calibration | None:
        entry = self._read().get(device)
        return None if entry is None else Calibration.from_pose(tuple(entry["p"]), tuple(entry["q"]))

    def store(self, device: str, calibration: Calibration) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with self._lock, open(self.path.with_suffix(".lock"), "a") as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)  # other gateway workers: read-modify-write one at a time
            data = self._read()
            data[device] = calibration.as_pose()
            tmp = self.path.with_suffix(f".{os.getpid()}.tmp")
            tmp.write_text(json.dumps(data, indent=2))
            os.replace(tmp, self.path)
