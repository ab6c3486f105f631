"""What both exporters read: a dataset's exportable episodes and their step arrays."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from sqlalchemy import select
from sqlalchemy.orm import Session

from backend.db.models import Dataset, Episode, EpisodeStatus
from backend.store.episodes import load_episode_arrays

DEFAULT_LABELS = ("success", "failure", "unlabelled")
"""Exported by default: every complete episode the operator did not discard (aborted ones never)."""
STATE_NAMES = [*(f"arm_q{i}" for i in range(1, 7)), "palm_x", "palm_y", "palm_z", "normal_x", "normal_y",
               "normal_z", "closure", "opposition", "object_x", "object_y", "object_z", "object_rel_x",
               "object_rel_y", "object_rel_z"]
ACTION_NAMES = [*(f"arm_dq{i}" for i in range(1, 7)), "closure", "opposition"]
STEP_ARRAYS = ("observation.state", "next.observation.state", "action", "next.reward", "next.done",
               "next.success")
DEFAULT_CONTROL_HZ = 24.0
"""The rate of episodes whose `meta` names none (the simulation's control rate)."""
OBJECTS = {"bottle": "bottle", "ball": "deformable ball", "drill": "drill"}
GYM_IDS = {"bottle": "dexlab/BottleGrasp-v0", "ball": "dexlab/BallGrasp-v0", "drill": "dexlab/DrillGrasp-v0"}
"""The Gymnasium ids `worker.sim` registers (a test keeps the two equal; the API never imports the sim)."""


def instruction(task: str) -> str:
    """The task as a language instruction, as language-conditioned policies expect it: "grasp the bottle"."""
    return f"grasp the {OBJECTS.get(task, task)}"


@dataclass(frozen=True)
class ExportEpisode:
    id: int
    task: str
    label: str
    arrays: dict[str, np.ndarray]
    control_hz: float

    @property
    def next_states(self) -> np.ndarray:
        """The state after each step; episodes recorded before `next.observation.state` was stored lack the
        final one, and repeat their last state there."""
        stored = self.arrays.get("next.observation.state")
        if stored is not None:
            return stored.astype(np.float32)
        state = self.arrays["observation.state"].astype(np.float32)
        return np.concatenate([state[1:], state[-1:]])


def exportable_episodes(session: Session, dataset: str, labels: Iterable[str] = DEFAULT_LABELS) -> list[ExportEpisode]:
    """Complete episodes of `dataset` with a step stream and one of `labels`, oldest first.

    Raises LookupError when the dataset does not exist or has no such episode.
    """
    labels = list(labels)
    if session.scalar(select(Dataset.id).where(Dataset.name == dataset)) is None:
        raise LookupError(f"no dataset named {dataset!r}")
    rows = list(session.scalars(select(Episode).join(Dataset).where(
        Dataset.name == dataset, Episode.status == EpisodeStatus.complete.value, Episode.label.in_(labels),
        Episode.num_steps > 0).order_by(Episode.id)))
    if not rows:
        raise LookupError(f"dataset {dataset!r} has no complete episodes with labels {sorted(labels)}")
    arrays = load_episode_arrays(session, [e.id for e in rows], STEP_ARRAYS)
    return [ExportEpisode(e.id, e.task, e.label, arrays[e.id],
                          float((e.meta or {}).get("control_hz", DEFAULT_CONTROL_HZ))) for e in rows]
