"""Episodes to export: random step arrays with a distinct true final state."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest


@pytest.fixture
def save_episode(db_session) -> Callable[..., int]:  # noqa: ANN001
    """`save_episode(steps, ...)` stores one episode in dataset `demo` and returns its id."""
    from backend.store.episodes import save_episode as save

    def factory(steps: int, *, status: str = "complete", label: str = "success", task: str = "bottle",
                control_hz: float = 24.0, next_states: bool = True) -> int:
        rng = np.random.default_rng(steps)
        states = rng.normal(size=(steps + 1, 20)).astype(np.float32)
        arrays = {"observation.state": states[:-1], "action": rng.uniform(-1, 1, (steps, 8)).astype(np.float32),
                  "next.reward": rng.normal(size=steps).astype(np.float32),
                  "next.done": np.arange(steps) == steps - 1, "next.success": np.arange(steps) == steps - 1,
                  "timestamp": np.arange(steps) / control_hz}
        if next_states:
            arrays["next.observation.state"] = states[1:]
        ep = save(db_session, dataset="demo", task=task, arrays=arrays, status=status, label=label,
                  meta={"control_hz": control_hz})
        db_session.commit()
        return ep.id

    return factory


def episode_states(steps: int) -> np.ndarray:
    """The (steps + 1, 20) states `save_episode(steps)` stored: each step's, then the final one."""
    return np.random.default_rng(steps).normal(size=(steps + 1, 20)).astype(np.float32)
