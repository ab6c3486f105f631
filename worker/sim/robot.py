"""The arm-hand robot in a PyBullet client: joint bookkeeping, finger coupling, IK and commands."""

from __future__ import annotations

import numpy as np
from pybullet_utils.bullet_client import BulletClient

from worker.sim.assets import ROBOT_URDF

ARM_JOINTS = ("joint1", "joint2", "joint3", "joint4", "joint5", "joint6")
# Hand actuators in the order of ``Robot.hand_state`` (Inspire: thumb yaw, thumb pitch, index .. little).
HAND_ACTUATORS = (
    "thumb_proximal_yaw_joint",
    "thumb_proximal_pitch_joint",
    "index_proximal_joint",
    "middle_proximal_joint",
    "ring_proximal_joint",
    "pinky_proximal_joint",
)
# Distal joints geared to an actuator: (follower, driver, ratio).
COUPLINGS = (
    ("index_intermediate_joint", "index_proximal_joint", 1.0),
    ("middle_intermediate_joint", "middle_proximal_joint", 1.0),
    ("ring_intermediate_joint", "ring_proximal_joint", 1.0),
    ("pinky_intermediate_joint", "pinky_proximal_joint", 1.0),
    ("thumb_intermediate_joint", "thumb_proximal_pitch_joint", 0.8),
    ("thumb_distal_joint", "thumb_proximal_pitch_joint", 0.8),
)
PALM_LINK = "palm"
FINGER_GROUPS = ("thumb", "index", "middle", "ring", "pinky")
ARM_FORCE = (150.0, 150.0, 100.0, 50.0, 50.0, 30.0)
HAND_FORCE = 2.0  # N m per hand actuator: firm enough to lift 0.3 kg, soft enough not to tunnel
HAND_MAX_VELOCITY = 4.0  # rad/s


class Robot:
    """A fixed-base arm with an Inspire-style hand, loaded once into ``client``."""

    def __init__(self, client: BulletClient) -> None:
        self.client = client
        self.body = client.loadURDF(str(ROBOT_URDF), useFixedBase=True, flags=client.URDF_USE_INERTIA_FROM_FILE)
        names = {}
        self.lower, self.upper = {}, {}
        for j in range(client.getNumJoints(self.body)):
            info = client.getJointInfo(self.body, j)
            names[info[1].decode()] = j
            names[info[12].decode()] = names.get(info[12].decode(), j)  # link name -> index
            self.lower[j], self.upper[j] = info[8], info[9]
        self.index = names
        self.arm = [names[n] for n in ARM_JOINTS]
        self.actuators = [names[n] for n in HAND_ACTUATORS]
        self.palm = names[PALM_LINK]
        self.movable = [
            j
            for j in range(client.getNumJoints(self.body))
            if client.getJointInfo(self.body, j)[2] != client.JOINT_FIXED
        ]
        self.arm_lower = np.array([self.lower[j] for j in self.arm])
        self.arm_upper = np.array([self.upper[j] for j in self.arm])
        self.hand_upper = np.array([self.upper[j] for j in self.actuators])
        self.links_by_group = {
            g: {j for n, j in names.items() if n.startswith(g) and not n.endswith("_joint")} for g in FINGER_GROUPS
        }
        self.links_by_group["palm"] = {self.palm}
        self.links_by_group["wrist"] = {names["link6"]}  # the tool flange counts as hand, not arm
        self.hand_links = set().union(*self.links_by_group.values())
        self.group_of_link = {j: g for g, links in self.links_by_group.items() for j in links}
        self.followers = [names[f] for f, _, _ in COUPLINGS]
        for follower, driver, ratio in COUPLINGS:
            f, d = names[follower], names[driver]
            client.setJointMotorControl2(self.body, f, client.VELOCITY_CONTROL, force=0.0)
            c = client.createConstraint(self.body, d, self.body, f, client.JOINT_GEAR, [0, 0, 1], [0, 0, 0], [0, 0, 0])
            # Bullet enforces q_driver + gearRatio * q_follower = 0; erp removes velocity-level drift.
            client.changeConstraint(c, gearRatio=-1.0 / ratio, maxForce=50.0, erp=0.8)
        for j, (lo, hi) in ((j, (self.lower[j], self.upper[j])) for j in self.movable):
            client.changeDynamics(self.body, j, jointLowerLimit=lo, jointUpperLimit=hi)
        for j in self.hand_links:
            client.changeDynamics(self.body, j, lateralFriction=1.5, spinningFriction=0.01, rollingFriction=0.0001)

    def reset_joints(self, arm_q: np.ndarray) -> None:
        """Teleport the arm to ``arm_q`` with an open hand and hold it there."""
        c = self.client
        for j, q in zip(self.arm, arm_q, strict=True):
            c.resetJointState(self.body, j, float(q))
        for j in self.actuators + self.followers:
            c.resetJointState(self.body, j, 0.0)
        self.command(np.asarray(arm_q, dtype=float), 0.0, 0.0)

    def command(self, arm_targets: np.ndarray, closure: float, opposition: float) -> None:
        """Position targets for the arm and the two hand-pose commands in [0, 1]."""
        c = self.client
        c.setJointMotorControlArray(
            self.body, self.arm, c.POSITION_CONTROL, targetPositions=list(arm_targets), forces=ARM_FORCE
        )
        hand = self.hand_upper * np.array([opposition, closure, closure, closure, closure, closure])
        for j, q in zip(self.actuators, hand, strict=True):
            c.setJointMotorControl2(
                self.body,
                j,
                c.POSITION_CONTROL,
                targetPosition=float(q),
                force=HAND_FORCE,
                maxVelocity=HAND_MAX_VELOCITY,
            )

    def joint_positions(self) -> tuple[np.ndarray, np.ndarray]:
        """(arm joint angles (6), hand actuator angles (6)) in one query."""
        states = self.client.getJointStates(self.body, self.arm + self.actuators)
        q = np.array([s[0] for s in states])
        return q[:6], q[6:]

    def arm_joint_positions(self) -> np.ndarray:
        return self.joint_positions()[0]

    def hand_state(self) -> np.ndarray:
        """Actuator angles: thumb yaw, thumb pitch, index, middle, ring, little (rad)."""
        return self.joint_positions()[1]

    def end_effector_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Palm frame (origin at the palm centre, +z = palm normal) in the base frame: (pos, quat_xyzw)."""
        s = self.client.getLinkState(self.body, self.palm, computeForwardKinematics=True)
        return np.array(s[4]), np.array(s[5])

    @staticmethod
    def palm_normal(quat_xyzw: np.ndarray) -> np.ndarray:
        """n_hand of eq. 7: the palm frame's +z axis (third column of the rotation matrix)."""
        x, y, z, w = quat_xyzw
        return np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])

    def inverse_kinematics(self, position: np.ndarray, quaternion_xyzw: np.ndarray, iterations: int = 1) -> np.ndarray:
        """Arm joint angles that put the palm frame at the pose, seeded from the current arm state.

        With ``iterations > 1`` the solve is refined by temporarily moving the arm to each solution
        and restoring it afterwards (used for far targets at reset time).
        """
        c = self.client
        saved = self.arm_joint_positions() if iterations > 1 else None
        for k in range(iterations):
            sol = c.calculateInverseKinematics(
                self.body, self.palm, list(position), list(quaternion_xyzw), maxNumIterations=50, residualThreshold=1e-5
            )
            q = np.clip(np.array(sol[:6]), self.arm_lower, self.arm_upper)
            if k < iterations - 1:
                for j, v in zip(self.arm, q, strict=True):
                    c.resetJointState(self.body, j, float(v))
        if saved is not None:
            for j, v in zip(self.arm, saved, strict=True):
                c.resetJointState(self.body, j, float(v))
        return q
