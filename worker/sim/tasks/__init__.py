"""Grasp tasks by name."""

from worker.sim.tasks.ball import BallTask
from worker.sim.tasks.base import Task
from worker.sim.tasks.bottle import BottleTask

TASK_CLASSES: dict[str, type[Task]] = {"bottle": BottleTask, "ball": BallTask}

__all__ = ["TASK_CLASSES", "Task"]
