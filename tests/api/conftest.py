"""Fixtures of the API tests: a client, tokens of each scope, and row factories."""

from __future__ import annotations

import hashlib
import math
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient


@pytest.fixture
def client(dexlab_env: dict[str, str]) -> Iterator[TestClient]:
    """A TestClient on a fresh app and database."""
    from backend.api.main import create_app

    with TestClient(create_app()) as test_client:
        yield test_client


@pytest.fixture
def auth(make_token: Callable[[str], str]) -> dict[str, dict[str, str]]:
    """Authorization headers per scope: auth["read"], auth["write"], auth["admin"]."""
    return {scope: {"Authorization": f"Bearer {make_token(scope)}"} for scope in ("read", "write", "admin")}


@pytest.fixture
def factory(dexlab_env: dict[str, str]) -> Callable[..., Any]:
    """`factory(what, **fields)` inserts a row (run, metrics, evaluation, episode, policy, robot) and returns its id."""
    from backend.db.engine import session_scope
    from backend.db.models import Evaluation, Metric, Policy, RobotEndpoint, Run
    from backend.store.episodes import save_episode

    def make(what: str, /, **fields: Any) -> int:
        with session_scope() as session:
            if what == "run":
                row = Run(**{"algorithm": "sac", "task": "bottle", "config": {"total_env_steps": 100},
                             "status": "succeeded", **fields})
            elif what == "metrics":
                n, key = fields.pop("n", 100), fields.pop("key", "charts/episodic_return")
                session.add_all(Metric(run_id=fields["run_id"], key=key, step=i, wall_time=1000.0 + i,
                                       value=math.sin(i / 10)) for i in range(n))
                return n
            elif what == "evaluation":
                row = Evaluation(**{"kind": "final", "n_episodes": 20, "success_rate": 0.8, "success_ci_low": 0.58,
                                    "success_ci_high": 0.92, "mean_reward": 512.5, **fields})
            elif what == "episode":
                steps = fields.pop("steps", 5)
                arrays = {"observation.state": np.zeros((steps, 20), np.float32),
                          "action": np.ones((steps, 8), np.float32), "next.reward": np.arange(steps, dtype=np.float32),
                          "next.done": np.zeros(steps, bool), "next.success": np.zeros(steps, bool),
                      "timestamp": np.arange(steps) / 10.0}
                row = save_episode(session, dataset=fields.pop("dataset", "demos"), task=fields.pop("task", "bottle"),
                                   arrays=arrays, **fields)
            elif what == "policy":
                data_dir = Path(dexlab_env["DEXLAB_DATA_DIR"])
                data_dir.mkdir(parents=True, exist_ok=True)
                weights = fields.pop("weights", b"fake-safetensors-bytes")
                path = data_dir / f"policy-{hashlib.sha256(weights).hexdigest()[:8]}.safetensors"
                path.write_bytes(weights)
                row = Policy(**{"name": "p", "algorithm": "cl-sac", "task": "bottle", "artifact_uri": str(path),
                                "sha256": hashlib.sha256(weights).hexdigest(), "size_bytes": len(weights),
                                "config": {"format": "dexlab-policy/1"}, **fields})
            elif what == "robot":
                row = RobotEndpoint(**{"name": "r1", "url": "ws://127.0.0.1:9/v1/robot", "token": "t", **fields})
            else:
                raise ValueError(what)
            session.add(row)
            session.flush()
            return row.id

    return make

