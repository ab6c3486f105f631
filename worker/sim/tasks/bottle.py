"""BottleGrasp: a rigid upright cylinder."""

from __future__ import annotations

from worker.sim.tasks.base import Task

RADIUS, HEIGHT, MASS = 0.033, 0.20, 0.25


class BottleTask(Task):
    name = "bottle"
    grasp_height = 0.09
    grasp_radius = RADIUS

    def load(self) -> int:
        c = self.client
        col = c.createCollisionShape(c.GEOM_CYLINDER, radius=RADIUS, height=HEIGHT)
        vis = c.createVisualShape(c.GEOM_CYLINDER, radius=RADIUS, length=HEIGHT, rgbaColor=[0.2, 0.5, 0.9, 1])
        body = c.createMultiBody(MASS, col, vis, basePosition=[0.45, 0, HEIGHT / 2])
        c.changeDynamics(body, -1, lateralFriction=1.0, spinningFriction=0.005, rollingFriction=0.0001)
        return body

    def rest_height(self) -> float:
        return HEIGHT / 2
