"""Episode storage: arrays round-trip, bad arrays are refused, datasets are created once under concurrency."""

from __future__ import annotations

import threading

import numpy as np
import pytest
from sqlalchemy import func, select

from backend.db.engine import get_sessionmaker
from backend.db.models import Dataset, EpisodeLabel, EpisodeStatus
from backend.store.episodes import load_training_arrays, save_episode


def _arrays(t: int = 5) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(t)
    return {"observation.state": rng.standard_normal((t, 20)).astype(np.float32),
            "action": rng.uniform(-1, 1, (t, 8)).astype(np.float32),
            "next.reward": np.ones(t, dtype=np.float32), "next.done": np.eye(1, t, t - 1, dtype=bool)[0]}


def test_arrays_round_trip_and_only_complete_successes_train(any_stack_env: dict[str, str]) -> None:
    arrays = _arrays()
    with get_sessionmaker()() as session:
        save_episode(session, dataset="d", task="bottle", arrays=arrays, label=EpisodeLabel.success)
        save_episode(session, dataset="d", task="bottle", arrays=_arrays(3), label=EpisodeLabel.failure)
        save_episode(session, dataset="d", task="bottle", arrays=_arrays(4), label=EpisodeLabel.success,
                     status=EpisodeStatus.aborted)
        session.commit()
        loaded = load_training_arrays(session, "d")
    assert len(loaded) == 1
    for name, array in arrays.items():
        np.testing.assert_array_equal(loaded[0][name], array)
        assert loaded[0][name].dtype == array.dtype


def test_nan_and_ragged_arrays_are_refused_and_nothing_is_written(dexlab_env: dict[str, str]) -> None:
    with get_sessionmaker()() as session:
        bad = _arrays()
        bad["action"][2, 3] = np.nan
        with pytest.raises(ValueError, match="NaN"):
            save_episode(session, dataset="d", task="bottle", arrays=bad)
        session.rollback()
        ragged = _arrays()
        ragged["action"] = ragged["action"][:3]
        with pytest.raises(ValueError, match="differ in length"):
            save_episode(session, dataset="d", task="bottle", arrays=ragged)
        session.rollback()
        assert session.scalar(select(func.count()).select_from(Dataset)) == 0


def test_concurrent_first_episodes_create_the_dataset_once(any_stack_env: dict[str, str]) -> None:
    errors: list[BaseException] = []
    barrier = threading.Barrier(4)

    def record() -> None:
        try:
            with get_sessionmaker()() as session:
                barrier.wait()
                save_episode(session, dataset="new", task="bottle", arrays=_arrays())
                session.commit()
        except BaseException as exc:  # noqa: BLE001 - collected for the assertion below
            errors.append(exc)

    threads = [threading.Thread(target=record) for _ in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert errors == []
    with get_sessionmaker()() as session:
        assert session.scalar(select(func.count()).select_from(Dataset).where(Dataset.name == "new")) == 1
        assert len(load_training_arrays(session, "new", labels=("unlabelled",))) == 4
