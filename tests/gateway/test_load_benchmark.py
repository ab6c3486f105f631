"""benchmarks/gateway_load.py's own bookkeeping: loss accounting with reported drops (its clients' flow control
is gateway.backoff, tested in test_backoff.py)."""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
gateway_load = importlib.import_module("gateway_load")


def _client(sent: list[int], acked: int, dropped: list[tuple[int, int, int]]) -> dict:
    return {"sent_seqs": np.array(sent), "acked": acked, "dropped": dropped}


def test_reported_drops_are_not_losses_and_acked_frames_must_be_stored() -> None:
    sent = list(range(0, 20, 2))  # the client skipped odd seqs
    ok = _client(sent, acked=18, dropped=[(4, 8, 3)])
    stored = np.array([0, 2, 10, 12, 14, 16, 18])
    assert gateway_load._accounting([ok], [stored]) == {
        "accepted": 7, "frames_dropped": 3, "frames_lost": 0, "acked_not_stored": 0, "dropped_but_stored": 0}
    missing = gateway_load._accounting([ok], [stored[stored != 12]])
    assert missing["frames_lost"] == 1 and missing["acked_not_stored"] == 1
    tail = gateway_load._accounting([_client(sent, acked=14, dropped=[])], [np.array([0, 2, 4, 6, 8, 10, 12, 14])])
    assert tail["frames_lost"] == 2 and tail["acked_not_stored"] == 0  # unacked tail: lost, but never acked


def test_the_floor_counts_every_sent_frame_as_accepted() -> None:
    counts = gateway_load._accounting([_client([0, 1, 2, 3], acked=2, dropped=[])], None)
    assert counts["accepted"] == 4 and counts["frames_lost"] == 0
