"""What every grasp task provides: its object, its random placement and its grasp geometry."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
from pybullet_utils.bullet_client import BulletClient

from worker.sim.rotations import matrix_to_quat

GRASP_GAP = 0.006  # m between the palm surface and the object at the grasp pose
RESET_CLEARANCE = 0.005
"""m: a reset placement must leave at least this gap between the object and every robot link at home."""


@dataclass(frozen=True)
class Region:
    """Where resets place the object: uniform x, y (m, robot base frame) and yaw (rad)."""

    x: tuple[float, float] = (0.40, 0.52)
    y: tuple[float, float] = (-0.12, 0.12)
    yaw: tuple[float, float] = (-np.pi, np.pi)


class Task(ABC):
    """One object to grasp. Subclasses build the object once; ``place`` moves it at every reset."""

    name: str
    grasp_height: float  # palm-centre height above the table at the grasp (m)
    grasp_radius: float  # object half-width seen by the palm at that height (m)
    grasp_shift: float = 0.0  # m the palm sits behind the object centre along the finger direction
    region: Region = Region()
    physics_options: dict[str, object] = {}
    revision: int = 4
    """Bumped when a change alters the episodes or the rewards of existing reset seeds, so result files made
    on an older revision are redone (2: placements touching the robot at home are redrawn; 3: a success or
    collision that ends the episode is charged for every step it had left; 4: for a fixed 50 steps instead,
    docs/sim.md)."""

    def __init__(self, client: BulletClient, **options: object) -> None:
        if options:
            raise ValueError(f"Unknown option(s) {sorted(options)} for task '{self.name}'.")
        self.client = client
        self.body = self.load()

    @classmethod
    def deformable_world(cls, options: dict[str, object]) -> bool:
        """Whether these task options need PyBullet's deformable world (slower, set before loading)."""
        return False

    @abstractmethod
    def load(self) -> int:
        """Create the object body and return its id."""

    def rest_height(self) -> float:
        """Height of the object frame above the table when it stands on it."""
        return 0.0

    def sample_pose(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """A random resting pose (pos, quat_xyzw) in ``region``."""
        r = self.region
        x, y = rng.uniform(*r.x), rng.uniform(*r.y)
        yaw = rng.uniform(*r.yaw)
        quat = np.array(self.client.getQuaternionFromEuler([0.0, 0.0, yaw]))
        return np.array([x, y, self.rest_height()]), quat

    def place(self, pos: np.ndarray, quat: np.ndarray) -> None:
        """Teleport the object at rest; parking it away first drops stale contact manifolds (determinism)."""
        c = self.client
        c.resetBasePositionAndOrientation(self.body, [0.0, 0.0, -10.0], [0, 0, 0, 1])
        c.performCollisionDetection()
        c.resetBasePositionAndOrientation(self.body, list(pos), list(quat))
        c.resetBaseVelocity(self.body, [0, 0, 0], [0, 0, 0])

    def gap_to(self, body: int, within: float) -> float:
        """Smallest distance (m) from the object to any link of `body`; `within` when nothing is that close."""
        points = self.client.getClosestPoints(body, self.body, within)
        return min((p[8] for p in points), default=within)

    def pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Object frame in the base frame: (pos, quat_xyzw)."""
        pos, quat = self.client.getBasePositionAndOrientation(self.body)
        return np.array(pos), np.array(quat)

    def grasp_pose(self, obj_pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Palm pose for a side power grasp: fingers point away from the robot, palm faces left.

        The palm frame's +x is the horizontal direction from the robot base to the object, +z (n_hand)
        is that direction turned 90 degrees left, so the thumb ends up on top (right hand).
        """
        radial = np.array([obj_pos[0], obj_pos[1], 0.0])
        x = radial / np.linalg.norm(radial)
        z = np.cross([0.0, 0.0, 1.0], x)
        y = np.cross(z, x)
        centre = np.array([obj_pos[0], obj_pos[1], self.grasp_height])
        position = centre - (self.grasp_radius + GRASP_GAP) * z - self.grasp_shift * x
        return position, matrix_to_quat(np.column_stack([x, y, z]))
