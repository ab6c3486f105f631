"""Save and load episodes with their per-step arrays (one transaction per episode)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from datetime import datetime
from typing import Any

import numpy as np
from sqlalchemy import insert, select
from sqlalchemy.dialects.postgresql import insert as pg_insert
from sqlalchemy.dialects.sqlite import insert as sqlite_insert
from sqlalchemy.orm import Session

from backend.db.base import utcnow
from backend.db.models import Dataset, Episode, EpisodeArray, EpisodeLabel, EpisodeStatus
from backend.store.arrays import decode, encode

STEP_KEYS = ("observation.state", "action", "next.reward", "next.done")


def get_or_create_dataset(session: Session, name: str, task: str | None = None) -> Dataset:
    """The dataset called `name`, created (empty) if it does not exist yet.

    Safe when several connections create the same new dataset at once: the insert ignores a
    conflicting name and the row is read back.
    """
    query = select(Dataset).where(Dataset.name == name)
    dataset = session.scalar(query)
    if dataset is None:
        dialect_insert = pg_insert if session.get_bind().dialect.name == "postgresql" else sqlite_insert
        session.execute(dialect_insert(Dataset).values(name=name, task=task)
                        .on_conflict_do_nothing(index_elements=["name"]))
        dataset = session.scalar(query)
    return dataset


def save_episode(
    session: Session,
    *,
    dataset: str,
    task: str,
    arrays: Mapping[str, np.ndarray],
    status: EpisodeStatus = EpisodeStatus.complete,
    label: EpisodeLabel = EpisodeLabel.unlabelled,
    operator: str = "",
    source: str = "gateway",
    notes: str = "",
    meta: dict[str, Any] | None = None,
    sim_success: bool | None = None,
    started_at: datetime | None = None,
) -> Episode:
    """Add one episode and its arrays to `session` (the caller's transaction commits it whole)."""
    num_steps = _check_step_arrays(arrays)
    hand_seq = arrays.get("hand.seq")
    episode = Episode(
        dataset=get_or_create_dataset(session, dataset, task),
        task=task,
        status=EpisodeStatus(status).value,
        label=EpisodeLabel(label).value,
        num_steps=num_steps,
        num_hand_frames=0 if hand_seq is None else len(hand_seq),
        sim_success=sim_success,
        operator=operator,
        source=source,
        notes=notes,
        meta=meta or {},
        started_at=started_at or utcnow(),
        ended_at=utcnow(),
    )
    session.add(episode)
    session.flush()
    rows = []
    for name, array in arrays.items():
        dtype, shape, data = encode(array)
        rows.append({"episode_id": episode.id, "name": name, "dtype": dtype, "shape": shape, "data": data})
    if rows:
        # Core executemany: one round trip for all arrays instead of one ORM object each.
        session.execute(insert(EpisodeArray), rows)
    return episode


def _check_step_arrays(arrays: Mapping[str, np.ndarray]) -> int:
    """Length T shared by every per-step array; raises ValueError on a mismatch or NaN."""
    lengths = {name: len(arrays[name]) for name in arrays if not name.startswith("hand.")}
    if not lengths:
        return 0
    if len(set(lengths.values())) != 1:
        raise ValueError(f"per-step arrays differ in length: {lengths}")
    for name, array in arrays.items():
        arr = np.asarray(array)
        if arr.dtype.kind == "f" and not np.isfinite(arr).all():
            raise ValueError(f"array {name!r} holds NaN or inf")
    return next(iter(lengths.values()))


def load_episode_arrays(session: Session, episode_ids: Iterable[int],
                        names: Iterable[str] | None = None) -> dict[int, dict[str, np.ndarray]]:
    """Arrays of the given episodes, keyed by episode id then array name, in one query."""
    ids = list(episode_ids)
    if not ids:
        return {}
    query = select(EpisodeArray.episode_id, EpisodeArray.name, EpisodeArray.dtype, EpisodeArray.shape,
                   EpisodeArray.data).where(EpisodeArray.episode_id.in_(ids))
    if names is not None:
        query = query.where(EpisodeArray.name.in_(list(names)))
    out: dict[int, dict[str, np.ndarray]] = {i: {} for i in ids}
    for episode_id, name, dtype, shape, data in session.execute(query):
        out[episode_id][name] = decode(dtype, shape, bytes(data))
    return out


def select_training_episodes(session: Session, dataset: str,
                             labels: Iterable[str] = (EpisodeLabel.success.value,),
                             limit: int | None = None) -> list[Episode]:
    """Complete episodes of `dataset` with one of `labels`, oldest first (aborted ones never)."""
    query = (select(Episode).join(Dataset).where(Dataset.name == dataset,
                                                 Episode.status == EpisodeStatus.complete.value,
                                                 Episode.label.in_(list(labels)))
             .order_by(Episode.id))
    if limit is not None:
        query = query.limit(limit)
    return list(session.scalars(query))


def load_training_arrays(session: Session, dataset: str,
                         labels: Iterable[str] = (EpisodeLabel.success.value,),
                         limit: int | None = None) -> list[dict[str, np.ndarray]]:
    """Per-episode step arrays (`STEP_KEYS`) of a dataset's training episodes, in episode order."""
    episodes = select_training_episodes(session, dataset, labels, limit)
    arrays = load_episode_arrays(session, [e.id for e in episodes], STEP_KEYS)
    return [arrays[e.id] for e in episodes]
