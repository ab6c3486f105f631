"""BallGrasp: a deformable ball, as a PyBullet soft body (FEM or mass-spring) or a compliant rigid sphere."""

from __future__ import annotations

import numpy as np
from pybullet_utils.bullet_client import BulletClient

from worker.sim.assets import BALL_MESH
from worker.sim.bullet_quiet import silenced
from worker.sim.tasks.base import Region, Task

RADIUS, MASS = 0.045, 0.15
MODES = ("compliant", "fem", "spring")
DEFAULT_MODE = "fem"
COLOUR = [0.95, 0.45, 0.1, 1]
# Compliant contact: a 0.15 kg ball under a ~4 N grip sinks a few millimetres (k = 2000 N/m).
CONTACT_STIFFNESS, CONTACT_DAMPING = 2000.0, 40.0


class BallTask(Task):
    """``mode`` picks the ball model; the soft modes need PyBullet's (slower) deformable world."""

    name = "ball"
    grasp_height = RADIUS + 0.008  # just above the equator, so the palm edge clears the table
    grasp_radius = RADIUS
    grasp_shift = 0.015  # cradle the ball toward the fingers, away from the wrist
    region = Region(x=(0.40, 0.52), y=(-0.12, 0.12), yaw=(-np.pi, np.pi))
    physics_options = {"numSolverIterations": 50}  # the FEM grasp slips with fewer (53% vs 100% expert)
    revision = 3  # no ball reset touched the robot (base revision 2): held events made it 2, a fixed hold 3

    def __init__(self, client: BulletClient, mode: str = DEFAULT_MODE) -> None:
        if mode not in MODES:
            raise ValueError(f"Unknown ball mode '{mode}'. Available: {', '.join(MODES)}")
        self.mode = mode
        super().__init__(client)

    @classmethod
    def deformable_world(cls, options: dict[str, object]) -> bool:
        return options.get("mode", DEFAULT_MODE) != "compliant"

    def load(self) -> int:
        c = self.client
        if self.mode == "compliant":
            col = c.createCollisionShape(c.GEOM_SPHERE, radius=RADIUS)
            vis = c.createVisualShape(c.GEOM_SPHERE, radius=RADIUS, rgbaColor=COLOUR)
            body = c.createMultiBody(MASS, col, vis, basePosition=[0.45, 0, RADIUS])
            c.changeDynamics(
                body,
                -1,
                lateralFriction=1.2,
                rollingFriction=0.002,
                spinningFriction=0.005,
                contactStiffness=CONTACT_STIFFNESS,
                contactDamping=CONTACT_DAMPING,
            )
            return body
        return self._load_soft([0.45, 0.0, RADIUS], [0.0, 0.0, 0.0, 1.0])

    def _load_soft(self, pos: list[float], quat: list[float]) -> int:
        fem = self.mode == "fem"
        with silenced((1,)):  # the native loader prints its node/link/face counts
            body = self.client.loadSoftBody(
                str(BALL_MESH),
                basePosition=pos,
                baseOrientation=quat,
                scale=RADIUS,
                mass=MASS,
                useNeoHookean=int(fem),
                NeoHookeanMu=6000,
                NeoHookeanLambda=10000,
                NeoHookeanDamping=0.05,
                useMassSpring=int(not fem),
                useBendingSprings=0,
                springElasticStiffness=200,
                springDampingStiffness=0.5,
                useSelfCollision=0,
                frictionCoeff=1.0,
                collisionMargin=0.002,
                useFaceContact=1,
            )
        self.client.changeVisualShape(body, -1, rgbaColor=COLOUR)
        return body

    def place(self, pos: np.ndarray, quat: np.ndarray) -> None:
        """Soft bodies are not covered by saveState/restoreState, so the 43-node mesh is rebuilt (~1.3 ms)."""
        if self.mode == "compliant":
            super().place(pos, quat)
            return
        self.client.removeBody(self.body)
        self.body = self._load_soft(list(pos), list(quat))

    def rest_height(self) -> float:
        return RADIUS

    def gap_to(self, body: int, within: float) -> float:
        """Closest points skip soft bodies, so the soft ball is measured as a rigid sphere of its radius."""
        if self.mode == "compliant":
            return super().gap_to(body, within)
        if getattr(self, "_proxy", None) is None:
            self._proxy = self.client.createCollisionShape(self.client.GEOM_SPHERE, radius=RADIUS)
        points = self.client.getClosestPoints(bodyA=body, bodyB=-1, distance=within, collisionShapeB=self._proxy,
                                              collisionShapePositionB=list(self.pose()[0]))
        return min((p[8] for p in points), default=within)

    def pose(self) -> tuple[np.ndarray, np.ndarray]:
        if self.mode == "compliant":
            return super().pose()
        nodes = np.array(self.client.getMeshData(self.body, -1, flags=self.client.MESH_DATA_SIMULATION_MESH)[1])
        return nodes.mean(axis=0), np.array([0.0, 0.0, 0.0, 1.0])
