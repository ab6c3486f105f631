"""Benchmark: open the run page of a run with 1,000,000 metric points.

Inserts N points (default 1,000,000, spread over --keys keys) into a fresh SQLite test database, then
times, through the real app (TestClient, same process, same run), what the run page fetches
(run detail + downsampled metrics of every key + evaluations) beside a raw full fetch of every point
(the CSV export), and reports the ratio.

    .venv/bin/python benchmarks/dashboard_metrics.py [--points 1000000] [--keys 1] [--max-points 1000]
"""

from __future__ import annotations

import argparse
import math
import os
import random
import statistics
import tempfile
import time
from pathlib import Path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=1_000_000)
    parser.add_argument("--keys", type=int, default=1)
    parser.add_argument("--max-points", type=int, default=1000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    tmp = Path(tempfile.mkdtemp(prefix="dexlab-bench-"))
    os.environ.update(DEXLAB_DATABASE_URL=f"sqlite:///{tmp}/bench.sqlite", DEXLAB_DATA_DIR=str(tmp / "data"),
                      DEXLAB_BROKER_URL=f"sqla+sqlite:///{tmp}/broker.sqlite", DEXLAB_SECRET_KEY="bench")
    from fastapi.testclient import TestClient

    from backend.api.main import create_app
    from backend.db import migrate
    from backend.db.engine import session_scope
    from backend.db.models import Run, Scope
    from backend.security import create_token
    from backend.store.metrics import write_points

    migrate.upgrade()
    per_key = args.points // args.keys
    with session_scope() as session:
        run = Run(algorithm="cl-sac", task="bottle", config={}, status="succeeded")
        session.add(run)
        session.flush()
        run_id = run.id
        token = create_token(session, scope=Scope.read)[1]
    t0 = time.perf_counter()
    rng = random.Random(0)
    with session_scope() as session:
        for k in range(args.keys):
            key = "charts/episodic_return" if k == 0 else f"losses/term_{k}"
            for start in range(0, per_key, 100_000):
                write_points(session, [
                    {"run_id": run_id, "key": key, "step": i, "wall_time": 1.7e9 + i * 0.01,
                     "value": 800 * (1 - math.exp(-i / (per_key / 5))) + rng.gauss(0, 30)}
                    for i in range(start, min(start + 100_000, per_key))])
    print(f"inserted {per_key * args.keys:,} points ({args.keys} key(s)) in {time.perf_counter() - t0:.1f} s")

    client = TestClient(create_app())
    headers = {"Authorization": f"Bearer {token}"}

    def page_open() -> int:
        client.get(f"/api/v1/runs/{run_id}", headers=headers).raise_for_status()
        response = client.get(f"/api/v1/runs/{run_id}/metrics", params={"max_points": args.max_points},
                              headers=headers)
        response.raise_for_status()
        client.get(f"/api/v1/runs/{run_id}/evaluations", headers=headers).raise_for_status()
        return sum(len(s["step"]) for s in response.json()["data"])

    def raw_fetch() -> int:
        response = client.get(f"/api/v1/runs/{run_id}/metrics.csv", headers=headers)
        response.raise_for_status()
        return response.text.count("\n") - 1

    def timed(fn) -> tuple[float, int]:  # noqa: ANN001
        times, size = [], 0
        for _ in range(args.repeat):
            start = time.perf_counter()
            size = fn()
            times.append(time.perf_counter() - start)
        return statistics.median(times), size

    start = time.perf_counter()
    page_open()
    cold_s = time.perf_counter() - start
    page_s, page_points = timed(page_open)
    raw_s, raw_points = timed(raw_fetch)
    print(f"run page open, first (cold, merged from rollups): {cold_s * 1000:.0f} ms")
    print(f"run page open, again (series unchanged, cached): median {page_s * 1000:.0f} ms, "
          f"{page_points:,} points returned")
    print(f"raw full fetch (CSV of every point): median {raw_s * 1000:.0f} ms, {raw_points:,} points returned")
    print(f"ratio raw / downsampled: cold {raw_s / cold_s:.1f}x, cached {raw_s / page_s:.1f}x; "
          f"cold page open under 1 s: {cold_s < 1.0}")


if __name__ == "__main__":
    main()
