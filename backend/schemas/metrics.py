"""Metric histories: downsampled series and per-key summaries."""

from __future__ import annotations

from pydantic import BaseModel


class MetricSeries(BaseModel):
    """One metric, column-wise. When `downsampled`, each index is a bucket of raw points:
    `value` its mean, `min`/`max` its extremes (kept exactly), `step`/`wall_time` its first point."""

    key: str
    total: int
    downsampled: bool
    step: list[int]
    wall_time: list[float]
    value: list[float]
    min: list[float]
    max: list[float]


class MetricsPublic(BaseModel):
    """The requested series of one run."""

    run_id: int
    data: list[MetricSeries]
    count: int


class MetricKey(BaseModel):
    """Summary of one metric key: size, range and last value (min/max/last, as the anchors ask)."""

    key: str
    count: int
    first_step: int
    last_step: int
    min: float
    max: float
    last: float


class MetricKeysPublic(BaseModel):
    """A page of metric keys of a run."""

    data: list[MetricKey]
    count: int
