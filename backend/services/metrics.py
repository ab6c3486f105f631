"""Metric histories with server-side min/max-bucket downsampling, done in SQL.

A series of N raw points is cut into `max_points` equal step ranges; each bucket answers its first step
and wall time, its mean, and its exact min and max, so spikes survive downsampling (MLflow's sampling
hides them). A whole long series is merged from its per-block rollups (`metric_rollups`, about one row
per 1,024 steps, written with the points), so a 1,000,000-point curve reads about a thousand rows; a
zoomed range is bucketed in SQL over the (run_id, key, step) index. Results are cached in-process
until the series grows.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Iterator

from sqlalchemy import func, select, text
from sqlalchemy.orm import Session

from backend.db.models import Metric, MetricRollup
from backend.schemas.metrics import MetricKey, MetricSeries

# Points are insert-only, so a bucketed series stays valid while its (count, last step) do not change.
_CACHE: OrderedDict[tuple, MetricSeries] = OrderedDict()
_CACHE_SIZE = 256
_CACHE_LOCK = threading.Lock()

_KEY_NAMES = text("""
WITH RECURSIVE k(key) AS (
  SELECT MIN(key) FROM metrics WHERE run_id = :run_id
  UNION ALL
  SELECT (SELECT MIN(key) FROM metrics WHERE run_id = :run_id AND key > k.key) FROM k WHERE k.key IS NOT NULL
)
SELECT key FROM k WHERE key IS NOT NULL""")


def metric_key_names(session: Session, run_id: int) -> list[str]:
    """The run's metric keys in order, by hopping along the (run_id, key, step) index (one probe per key)."""
    return list(session.scalars(_KEY_NAMES, {"run_id": run_id}))


def metric_keys(session: Session, run_id: int) -> list[MetricKey]:
    """Every key of a run with count, step range, min, max and last value, sorted by key."""
    rows = session.execute(
        select(Metric.key, func.count(), func.min(Metric.step), func.max(Metric.step),
               func.min(Metric.value), func.max(Metric.value))
        .where(Metric.run_id == run_id).group_by(Metric.key).order_by(Metric.key)
    ).all()
    out = []
    for key, count, first, last_step, vmin, vmax in rows:
        last = session.scalar(select(Metric.value).where(Metric.run_id == run_id, Metric.key == key,
                                                         Metric.step == last_step))
        out.append(MetricKey(key=key, count=count, first_step=first, last_step=last_step, min=vmin, max=vmax,
                             last=last))
    return out


def metric_series(session: Session, run_id: int, key: str, *, max_points: int,
                  step_min: int | None = None, step_max: int | None = None) -> MetricSeries:
    """One key of one run, raw when it has at most `max_points` points, else min/max-bucketed."""
    where = [Metric.run_id == run_id, Metric.key == key]
    if step_min is not None:
        where.append(Metric.step >= step_min)
    if step_max is not None:
        where.append(Metric.step <= step_max)
    total, lo, hi = session.execute(select(func.count(), func.min(Metric.step), func.max(Metric.step))
                                    .where(*where)).one()
    if total <= max_points:
        rows = session.execute(select(Metric.step, Metric.wall_time, Metric.value).where(*where)
                               .order_by(Metric.step)).all()
        values = [r[2] for r in rows]
        return MetricSeries(key=key, total=total, downsampled=False, step=[r[0] for r in rows],
                            wall_time=[r[1] for r in rows], value=values, min=values, max=values)
    cache_key = (str(session.get_bind().url), run_id, key, max_points, step_min, step_max, total, hi)
    with _CACHE_LOCK:
        if cache_key in _CACHE:
            _CACHE.move_to_end(cache_key)
            return _CACHE[cache_key]
    rows = None
    if step_min is None and step_max is None:
        rows = _buckets_from_rollups(session, run_id, key, max_points)
    if rows is None:
        rows = _buckets_from_points(session, where, lo, hi, max_points)
    series = MetricSeries(key=key, total=total, downsampled=True, step=[r[0] for r in rows],
                          wall_time=[r[1] for r in rows], value=[float(r[2]) for r in rows],
                          min=[r[3] for r in rows], max=[r[4] for r in rows])
    with _CACHE_LOCK:
        _CACHE[cache_key] = series
        while len(_CACHE) > _CACHE_SIZE:
            _CACHE.popitem(last=False)
    return series


def _buckets_from_rollups(session: Session, run_id: int, key: str, max_points: int) -> list[tuple] | None:
    """Buckets merged from per-block rollups, or None when the blocks are too coarse for `max_points`."""
    blocks = session.execute(
        select(MetricRollup.block, MetricRollup.first_step, MetricRollup.first_wall_time, MetricRollup.count,
               MetricRollup.total, MetricRollup.min_value, MetricRollup.max_value)
        .where(MetricRollup.run_id == run_id, MetricRollup.key == key).order_by(MetricRollup.block)
    ).all()
    if len(blocks) < max_points // 2:
        return None
    first, span = blocks[0][0], blocks[-1][0] - blocks[0][0] + 1
    merged: dict[int, list] = {}
    for block, step, wall, count, total, vmin, vmax in blocks:
        bucket = (block - first) * max_points // span
        agg = merged.get(bucket)
        if agg is None:
            merged[bucket] = [step, wall, total, count, vmin, vmax]
        else:
            agg[2] += total
            agg[3] += count
            agg[4], agg[5] = min(agg[4], vmin), max(agg[5], vmax)
    return [(a[0], a[1], a[2] / a[3], a[4], a[5]) for _, a in sorted(merged.items())]


def _buckets_from_points(session: Session, where: list, lo: int, hi: int, max_points: int) -> list[tuple]:
    """Buckets computed over the raw points (zoomed ranges, or series too short for rollups)."""
    bucket = ((Metric.step - lo) * max_points // (hi - lo + 1)).label("bucket")
    return session.execute(
        select(func.min(Metric.step), func.min(Metric.wall_time), func.avg(Metric.value),
               func.min(Metric.value), func.max(Metric.value))
        .where(*where).group_by(bucket).order_by(bucket)
    ).all()


def iter_metrics_csv(session: Session, run_id: int, keys: list[str] | None, batch: int = 20_000
                     ) -> Iterator[str]:
    """Raw points as CSV lines (`key,step,wall_time,value`), streamed in key then step order."""
    yield "key,step,wall_time,value\n"
    query = select(Metric.key, Metric.step, Metric.wall_time, Metric.value).where(Metric.run_id == run_id)
    if keys:
        query = query.where(Metric.key.in_(keys))
    result = session.execute(query.order_by(Metric.key, Metric.step).execution_options(yield_per=batch))
    for rows in result.partitions(batch):
        yield "".join(f"{k},{s},{w!r},{v!r}\n" for k, s, w, v in rows)
