"""Helpers of the API tests."""

from __future__ import annotations

from typing import Any


def count_rows(model: Any) -> int:
    """Rows in the table of `model` (to assert that refused requests wrote nothing)."""
    from sqlalchemy import func, select

    from backend.db.engine import get_sessionmaker

    with get_sessionmaker()() as session:
        return session.scalar(select(func.count()).select_from(model))
