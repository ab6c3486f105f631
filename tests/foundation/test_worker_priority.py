"""`dexlab worker` lowers its own CPU priority, so a realtime teleop loop on the same host stays ahead of training.

(docs/benchmarks.md: with two training jobs beside the simulated headset, realtime demos succeeded 46/60 times
with the workers at the gateway's priority and 119/120 times with them 10 nice levels lower.)
"""

from __future__ import annotations

import os
from pathlib import Path

from tests.utils.processes import start_worker, stop_process


def _nice(pid: int) -> int:
    return os.getpriority(os.PRIO_PROCESS, pid)


def test_worker_nice_defaults_to_ten() -> None:
    from backend.config import Settings

    assert Settings.model_fields["worker_nice"].default == 10


def test_worker_runs_its_nice_levels_below_its_parent(dexlab_env: dict[str, str], tmp_path: Path) -> None:
    # (the test stacks set DEXLAB_WORKER_NICE=0 for every other worker the suite starts)
    worker = start_worker({**dexlab_env, "DEXLAB_WORKER_NICE": "10"}, tmp_path, "nice")
    try:
        assert _nice(worker.pid) == min(_nice(0) + 10, 19)
    finally:
        stop_process(worker)


def test_worker_nice_zero_keeps_the_parents_priority(dexlab_env: dict[str, str], tmp_path: Path) -> None:
    assert dexlab_env["DEXLAB_WORKER_NICE"] == "0"
    worker = start_worker(dexlab_env, tmp_path, "plain")
    try:
        assert _nice(worker.pid) == _nice(0)
    finally:
        stop_process(worker)
