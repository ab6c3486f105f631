"""Write metric points and keep their per-block rollups in step (one transaction)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from sqlalchemy import delete, func, insert, select
from sqlalchemy.dialects.postgresql import insert as pg_insert
from sqlalchemy.dialects.sqlite import insert as sqlite_insert
from sqlalchemy.orm import Session

from backend.db.models import ROLLUP_BLOCK, Metric, MetricRollup


def _insert_for(session: Session):  # noqa: ANN202 - dialect-specific insert constructor
    return pg_insert if session.get_bind().dialect.name == "postgresql" else sqlite_insert


def write_points(session: Session, points: Iterable[Mapping[str, object]]) -> int:
    """Insert points (run_id, key, step, wall_time, value); an existing (run, key, step) is ignored.

    Returns how many were new; only those are added to the rollups.
    """
    rows = list(points)
    if not rows:
        return 0
    insert_ = _insert_for(session)
    stmt = (insert_(Metric).on_conflict_do_nothing(index_elements=["run_id", "key", "step"])
            .returning(Metric.run_id, Metric.key, Metric.step, Metric.wall_time, Metric.value))
    inserted = session.execute(stmt, rows).all()
    blocks: dict[tuple[int, str, int], list[float]] = {}
    for run_id, key, step, wall, value in inserted:
        agg = blocks.get((run_id, key, step // ROLLUP_BLOCK))
        if agg is None:
            blocks[(run_id, key, step // ROLLUP_BLOCK)] = [step, wall, 1, value, value, value]
            continue
        if step < agg[0]:
            agg[0], agg[1] = step, wall
        agg[2] += 1
        agg[3] += value
        agg[4] = min(agg[4], value)
        agg[5] = max(agg[5], value)
    if blocks:
        _upsert_blocks(session, blocks)
    return len(inserted)


def _upsert_blocks(session: Session, blocks: dict[tuple[int, str, int], list[float]]) -> None:
    """Add block aggregates; steps arrive in increasing order, so an existing block keeps its first step."""
    postgres = session.get_bind().dialect.name == "postgresql"
    least, greatest = (func.least, func.greatest) if postgres else (func.min, func.max)
    stmt = _insert_for(session)(MetricRollup)
    current, new = MetricRollup.__table__.c, stmt.excluded
    stmt = stmt.on_conflict_do_update(
        index_elements=["run_id", "key", "block"],
        set_={"count": current.count + new.count, "total": current.total + new.total,
              "min_value": least(current.min_value, new.min_value),
              "max_value": greatest(current.max_value, new.max_value)},
    )
    session.execute(stmt, [
        {"run_id": run_id, "key": key, "block": block, "first_step": a[0], "first_wall_time": a[1], "count": a[2],
         "total": a[3], "min_value": a[4], "max_value": a[5]}
        for (run_id, key, block), a in blocks.items()])


def delete_points_from(session: Session, run_id: int, step: int) -> None:
    """Drop a run's points at or after `step` (a resumed run re-logs them) and rebuild their rollups."""
    session.execute(delete(Metric).where(Metric.run_id == run_id, Metric.step >= step))
    first_block = step // ROLLUP_BLOCK
    session.execute(delete(MetricRollup).where(MetricRollup.run_id == run_id, MetricRollup.block >= first_block))
    block = (Metric.step // ROLLUP_BLOCK).label("block")
    rebuilt = select(Metric.run_id, Metric.key, block, func.min(Metric.step), func.min(Metric.wall_time),
                     func.count(), func.sum(Metric.value), func.min(Metric.value), func.max(Metric.value)) \
        .where(Metric.run_id == run_id, Metric.step >= first_block * ROLLUP_BLOCK) \
        .group_by(Metric.run_id, Metric.key, block)
    session.execute(insert(MetricRollup).from_select(
        ["run_id", "key", "block", "first_step", "first_wall_time", "count", "total", "min_value", "max_value"],
        rebuilt))
