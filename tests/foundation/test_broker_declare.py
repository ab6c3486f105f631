"""Workers started together on a fresh embedded broker all come up (the queue-creation race)."""

from __future__ import annotations

import multiprocessing
from pathlib import Path

from worker.preflight import declare_queues

QUEUES = ["train", "eval", "default"]


def _declare(url: str, barrier, errors) -> None:  # noqa: ANN001 (multiprocessing proxies)
    barrier.wait()
    try:
        declare_queues(url, QUEUES)
    except Exception as exc:  # noqa: BLE001 - any failure is the test's finding
        errors.append(f"{type(exc).__name__}: {exc}".splitlines()[0])


def test_workers_declaring_the_same_queues_at_once_all_succeed(tmp_path: Path) -> None:
    ctx = multiprocessing.get_context("spawn")
    with ctx.Manager() as manager:
        for attempt in range(3):  # each attempt on a fresh broker file, all processes released at once
            url = f"sqla+sqlite:///{tmp_path}/broker-{attempt}.sqlite"
            barrier, errors = manager.Barrier(6), manager.list()
            procs = [ctx.Process(target=_declare, args=(url, barrier, errors)) for _ in range(6)]
            for proc in procs:
                proc.start()
            for proc in procs:
                proc.join(60)
            assert [p.exitcode for p in procs] == [0] * 6
            assert list(errors) == []
