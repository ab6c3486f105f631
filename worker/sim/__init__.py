"""Simulated grasping tasks for the dexlab arm-hand; importing this registers the Gymnasium ids."""

from __future__ import annotations

import inspect
from typing import Any

import gymnasium as gym

import worker.sim.bullet_quiet  # noqa: F401 - first: imports pybullet without its banner
from worker.sim.env import DexGraspEnv
from worker.sim.tasks import TASK_CLASSES

TASKS: tuple[str, ...] = tuple(TASK_CLASSES)
ENV_IDS = {"bottle": "dexlab/BottleGrasp-v0", "ball": "dexlab/BallGrasp-v0", "drill": "dexlab/DrillGrasp-v0"}


def make_env(task: str, **options: Any) -> gym.Env:
    """Build the env for ``task`` (one of ``TASKS``); options are ``DexGraspEnv`` keyword arguments."""
    if task not in TASKS:
        raise ValueError(f"Unknown task '{task}'. Available: {', '.join(TASKS)}")
    valid = [n for n in inspect.signature(DexGraspEnv).parameters if n != "task"]
    unknown = sorted(set(options) - set(valid))
    if unknown:
        raise ValueError(f"Unknown option(s) {unknown}. Available: {', '.join(valid)}")
    return DexGraspEnv(task, **options)


for _task in TASKS:
    if ENV_IDS[_task] not in gym.registry:
        gym.register(ENV_IDS[_task], entry_point="worker.sim.env:DexGraspEnv", kwargs={"task": _task})

__all__ = ["ENV_IDS", "TASKS", "DexGraspEnv", "make_env"]
