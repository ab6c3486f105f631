"""DrillGrasp: a compound rigid power drill (battery base, handle, motor body, chuck) grasped at the handle.

The object frame sits at the handle centre; the drill's +x is the chuck direction.
"""

from __future__ import annotations

import numpy as np

from worker.sim.tasks.base import Region, Task

HANDLE_R, HANDLE_CENTRE_Z = 0.02, 0.08
MASS = 0.45
# Chuck direction, counter-clockwise from the robot-to-drill direction: from straight away to past the
# far (left) side, so the motor body never overhangs the palm's approach path on the right.
YAW_RANGE = (0.0, 1.9)


class DrillTask(Task):
    name = "drill"
    grasp_height = HANDLE_CENTRE_Z
    grasp_radius = HANDLE_R
    region = Region(x=(0.40, 0.50), y=(-0.12, 0.12), yaw=YAW_RANGE)

    def load(self) -> int:
        c = self.client
        along_x = c.getQuaternionFromEuler([0.0, np.pi / 2, 0.0])
        parts = [  # shape, dimensions, position in the object frame, orientation, colour
            (
                c.GEOM_BOX,
                {"halfExtents": [0.05, 0.035, 0.015]},
                [0.02, 0.0, -0.065],
                [0, 0, 0, 1],
                [0.15, 0.15, 0.15, 1],
            ),
            (c.GEOM_CYLINDER, {"radius": HANDLE_R, "height": 0.10}, [0.0, 0.0, 0.0], [0, 0, 0, 1], [0.1, 0.6, 0.3, 1]),
            (c.GEOM_CYLINDER, {"radius": 0.03, "height": 0.14}, [0.05, 0.0, 0.08], along_x, [0.1, 0.6, 0.3, 1]),
            (c.GEOM_CYLINDER, {"radius": 0.012, "height": 0.04}, [0.14, 0.0, 0.08], along_x, [0.3, 0.3, 0.3, 1]),
        ]
        col = c.createCollisionShapeArray(
            [p[0] for p in parts],
            radii=[p[1].get("radius", 0) for p in parts],
            halfExtents=[p[1].get("halfExtents", [0, 0, 0]) for p in parts],
            lengths=[p[1].get("height", 0) for p in parts],
            collisionFramePositions=[p[2] for p in parts],
            collisionFrameOrientations=[p[3] for p in parts],
        )
        vis = c.createVisualShapeArray(
            [p[0] for p in parts],
            radii=[p[1].get("radius", 0) for p in parts],
            halfExtents=[p[1].get("halfExtents", [0, 0, 0]) for p in parts],
            lengths=[p[1].get("height", 0) for p in parts],
            rgbaColors=[p[4] for p in parts],
            visualFramePositions=[p[2] for p in parts],
            visualFrameOrientations=[p[3] for p in parts],
        )
        # PyBullet reports a base's pose at its inertial frame, so the centre of mass is kept at the handle
        # centre (the object frame); the battery base still supports it.
        body = c.createMultiBody(MASS, col, vis, basePosition=[0.45, 0, HANDLE_CENTRE_Z])
        c.changeDynamics(body, -1, lateralFriction=1.0, spinningFriction=0.005, rollingFriction=0.0001)
        return body

    def rest_height(self) -> float:
        return HANDLE_CENTRE_Z

    def sample_pose(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """Yaw is drawn around the direction from the robot to the drill."""
        pos, _ = super().sample_pose(rng)
        yaw = np.arctan2(pos[1], pos[0]) + rng.uniform(*self.region.yaw)
        return pos, np.array(self.client.getQuaternionFromEuler([0.0, 0.0, yaw]))
