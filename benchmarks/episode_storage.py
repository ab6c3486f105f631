"""Benchmark: insert and load a 500,000-step dataset, column-wise (ours) vs one row per step (peer).

    python benchmarks/episode_storage.py [--steps 500000] [--database-url URL]

Both layouts run on the same database in the same process, so the ratio is what to compare on a
shared, noisy machine. Without --database-url it runs on a temporary SQLite file, and also on
PostgreSQL when DEXLAB_TEST_DATABASE_URL is set.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
import uuid
from contextlib import contextmanager
from pathlib import Path

import numpy as np
from sqlalchemy import (
    Column,
    Float,
    Integer,
    LargeBinary,
    MetaData,
    Table,
    insert,
    select,
)
from sqlalchemy.orm import Session

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # for tests.utils (temporary databases)

STEPS_PER_EPISODE = 100
REWARD_TERMS = ("dist", "smooth", "succ", "pose")
EVENTS = ("success", "collision", "contact")


def episode_arrays(rng: np.random.Generator, t: int) -> dict[str, np.ndarray]:
    """One synthetic episode with every array a recorded episode has."""
    arrays = {
        "observation.state": rng.standard_normal((t, 20), dtype=np.float32),
        "action": rng.uniform(-1, 1, (t, 8)).astype(np.float32),
        "next.reward": rng.standard_normal(t, dtype=np.float32),
        "next.done": np.zeros(t, dtype=bool),
        "next.success": np.zeros(t, dtype=bool),
        "timestamp": np.arange(t, dtype=np.float64) / 20.0,
    }
    arrays["next.done"][-1] = True
    for term in REWARD_TERMS:
        arrays[f"reward.{term}"] = rng.standard_normal(t, dtype=np.float32)
    for event in EVENTS:
        arrays[f"event.{event}"] = np.zeros(t, dtype=bool)
    return arrays


def bench_columnar(url: str, episodes: list[dict[str, np.ndarray]]) -> dict[str, float]:
    """Ours: save_episode per episode (a transaction per 100 episodes), load_training_arrays."""
    from backend.db import migrate
    from backend.db.engine import build_engine
    from backend.store.episodes import load_training_arrays, save_episode

    migrate.upgrade(database_url=url)
    engine = build_engine(url)
    start = time.perf_counter()
    with Session(engine) as session:
        for i, arrays in enumerate(episodes):
            save_episode(session, dataset="bench", task="bottle", arrays=arrays, label="success")
            if i % 100 == 99:
                session.commit()
        session.commit()
    insert_s = time.perf_counter() - start
    start = time.perf_counter()
    with Session(engine) as session:
        loaded = load_training_arrays(session, "bench")
        states = np.concatenate([e["observation.state"] for e in loaded])
        actions = np.concatenate([e["action"] for e in loaded])
    load_s = time.perf_counter() - start
    assert states.shape == (len(episodes) * STEPS_PER_EPISODE, 20) and actions.shape[1] == 8
    engine.dispose()
    return {"insert_s": insert_s, "load_s": load_s}


def bench_row_per_step(url: str, episodes: list[dict[str, np.ndarray]]) -> dict[str, float]:
    """Peer: one row per step with a column per scalar and the state/action vectors as blobs."""
    from backend.db.engine import build_engine

    engine = build_engine(url)
    meta = MetaData()
    scalar_cols = ["reward", "done", "success", "timestamp", *[f"r_{t}" for t in REWARD_TERMS],
                   *[f"e_{e}" for e in EVENTS]]
    table = Table(f"bench_steps_{uuid.uuid4().hex[:8]}", meta, Column("id", Integer, primary_key=True),
                  Column("episode", Integer, index=True), Column("t", Integer),
                  Column("state", LargeBinary), Column("action", LargeBinary),
                  *[Column(c, Float) for c in scalar_cols])
    meta.create_all(engine)
    start = time.perf_counter()
    with engine.begin() as conn:
        for ep, arrays in enumerate(episodes):
            rows = [{"episode": ep, "t": t, "state": arrays["observation.state"][t].tobytes(),
                     "action": arrays["action"][t].tobytes(), "reward": float(arrays["next.reward"][t]),
                     "done": float(arrays["next.done"][t]), "success": float(arrays["next.success"][t]),
                     "timestamp": float(arrays["timestamp"][t]),
                     **{f"r_{k}": float(arrays[f"reward.{k}"][t]) for k in REWARD_TERMS},
                     **{f"e_{k}": float(arrays[f"event.{k}"][t]) for k in EVENTS}}
                    for t in range(len(arrays["action"]))]
            conn.execute(insert(table), rows)
    insert_s = time.perf_counter() - start
    start = time.perf_counter()
    with engine.connect() as conn:
        result = conn.execute(select(table.c.state, table.c.action, table.c.reward).order_by(table.c.episode,
                                                                                          table.c.t))
        rows = result.all()
    states = np.frombuffer(b"".join(r[0] for r in rows), dtype=np.float32).reshape(-1, 20)
    actions = np.frombuffer(b"".join(r[1] for r in rows), dtype=np.float32).reshape(-1, 8)
    load_s = time.perf_counter() - start
    assert states.shape[0] == actions.shape[0] == len(episodes) * STEPS_PER_EPISODE
    meta.drop_all(engine)
    engine.dispose()
    return {"insert_s": insert_s, "load_s": load_s}


@contextmanager
def database(kind: str):  # noqa: ANN201
    """A fresh, empty database of `kind` ('sqlite' or 'postgresql'), dropped afterwards."""
    if kind == "sqlite":
        with tempfile.TemporaryDirectory() as tmp:
            yield f"sqlite:///{tmp}/bench.sqlite"
        return
    from tests.utils.stack import temporary_postgres_database

    with temporary_postgres_database(os.environ["DEXLAB_TEST_DATABASE_URL"], prefix="dexlab_bench") as url:
        yield url


def main() -> None:
    """Run both layouts on SQLite (and PostgreSQL when configured); print a table and JSON lines."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=500_000)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    episodes = [episode_arrays(rng, STEPS_PER_EPISODE) for _ in range(args.steps // STEPS_PER_EPISODE)]
    kinds = ["sqlite"] + (["postgresql"] if os.environ.get("DEXLAB_TEST_DATABASE_URL") else [])
    print(f"{'database':<11} {'layout':<13} {'insert s':>9} {'load s':>8} {'load steps/s':>13}")
    for kind in kinds:
        results = {}
        for layout, bench in (("columnar", bench_columnar), ("row-per-step", bench_row_per_step)):
            with database(kind) as url:
                results[layout] = bench(url, episodes)
            r = results[layout]
            rate = args.steps / r["load_s"]
            print(f"{kind:<11} {layout:<13} {r['insert_s']:>9.2f} {r['load_s']:>8.2f} {rate:>13,.0f}")
        ratio = {k: results["row-per-step"][k] / results["columnar"][k] for k in ("insert_s", "load_s")}
        print(f"{kind:<11} {'speed-up':<13} {ratio['insert_s']:>8.1f}x {ratio['load_s']:>7.1f}x")
        flat = {f"{layout}_{k}": v for layout, r in results.items() for k, v in r.items()}
        print(json.dumps({"database": kind, "steps": args.steps, **flat}))


if __name__ == "__main__":
    main()
