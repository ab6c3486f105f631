"""Grasp tasks by name."""

from worker.sim.tasks.ball import BallTask
from worker.sim.tasks.base import Task
from worker.sim.tasks.bottle import BottleTask
from worker.sim.tasks.drill import DrillTask

TASK_CLASSES: dict[str, type[Task]] = {"bottle": BottleTask, "ball": BallTask, "drill": DrillTask}

__all__ = ["TASK_CLASSES", "Task"]
