"""Read run rows back in integration tests."""

from __future__ import annotations

from backend.db.engine import get_sessionmaker
from backend.db.models import Run, RunStatus


def run_row(run_id: int) -> Run:
    """A fresh copy of the run's row."""
    with get_sessionmaker()() as session:
        return session.get(Run, run_id)


def run_finished(run_id: int) -> bool:
    """True once the run reached a terminal state."""
    return RunStatus(run_row(run_id).status).finished
