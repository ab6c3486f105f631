"""Metric points and their per-block rollups stay consistent on each database."""

from __future__ import annotations

from sqlalchemy import func, select

from backend.db.engine import get_sessionmaker
from backend.db.models import ROLLUP_BLOCK, Metric, MetricRollup, Run
from backend.store.metrics import delete_points_from, write_points


def _rollup_totals(session, run_id: int) -> tuple[int, float, float, float]:  # noqa: ANN001
    return session.execute(select(func.sum(MetricRollup.count), func.sum(MetricRollup.total),
                                  func.min(MetricRollup.min_value), func.max(MetricRollup.max_value))
                           .where(MetricRollup.run_id == run_id)).one()


def _raw_totals(session, run_id: int) -> tuple[int, float, float, float]:  # noqa: ANN001
    return session.execute(select(func.count(), func.sum(Metric.value), func.min(Metric.value),
                                  func.max(Metric.value)).where(Metric.run_id == run_id)).one()


def test_rollups_match_points_through_duplicates_and_resume(any_stack_env: dict[str, str]) -> None:
    with get_sessionmaker()() as session:
        run = Run(algorithm="sac", task="bottle", config={})
        session.add(run)
        session.commit()
        points = [{"run_id": run.id, "key": "loss", "step": s, "wall_time": float(s), "value": float((s * 7) % 13)}
                  for s in range(3 * ROLLUP_BLOCK + 17)]
        assert write_points(session, points[:2000]) == 2000
        assert write_points(session, points[1500:]) == len(points) - 2000  # overlap ignored, not double counted
        session.commit()
        assert _rollup_totals(session, run.id) == _raw_totals(session, run.id)
        blocks = session.scalar(select(func.count()).select_from(MetricRollup).where(MetricRollup.run_id == run.id))
        assert blocks == 4
        delete_points_from(session, run.id, 2500)
        session.commit()
        assert _raw_totals(session, run.id)[0] == 2500
        assert _rollup_totals(session, run.id) == _raw_totals(session, run.id)


def test_long_series_from_rollups_keeps_extremes(dexlab_env: dict[str, str]) -> None:
    from backend.services.metrics import metric_series

    with get_sessionmaker()() as session:
        run = Run(algorithm="sac", task="bottle", config={})
        session.add(run)
        session.commit()
        values = [float(s % 97) for s in range(8 * ROLLUP_BLOCK)]
        values[5000] = 1e6  # a spike the curve must not lose
        write_points(session, [{"run_id": run.id, "key": "r", "step": s, "wall_time": float(s), "value": v}
                               for s, v in enumerate(values)])
        session.commit()
        series = metric_series(session, run.id, "r", max_points=8)
        zoomed = metric_series(session, run.id, "r", max_points=8, step_min=0, step_max=len(values) - 1)
    assert series.downsampled and len(series.step) == 8 and series.step[0] == 0
    assert max(series.max) == 1e6 == max(zoomed.max) and min(series.min) == 0.0
    assert abs(sum(series.value) / 8 - sum(values) / len(values)) < 1e-6
