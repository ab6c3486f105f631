"""The Gymnasium environment: one PyBullet world per env, one task object, eq. 4 reward."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pybullet as pb
from gymnasium import spaces
from pybullet_utils.bullet_client import BulletClient

from worker.sim.bullet_quiet import silenced
from worker.sim.events import Events, detect_events, read_contacts
from worker.sim.perception import NoisyDetector, ObjectDetector
from worker.sim.reward import RewardConfig, cos_psi, reward_terms
from worker.sim.robot import Robot
from worker.sim.tasks import TASK_CLASSES
from worker.sim.tasks.base import RESET_CLEARANCE

PHYSICS_HZ = 240
"""Physics rate (PyBullet default time step 1/240 s)."""
SOLVER_ITERATIONS = 20
"""Solver iterations per physics step for rigid tasks (PyBullet's 50 costs ~40% more, same grasps)."""
CONTROL_HZ = 24
"""Control rate: one env step = PHYSICS_HZ / CONTROL_HZ = 10 physics steps."""
EPISODE_STEPS = 100
"""T, steps per episode (the paper's maximum trajectory length)."""
MAX_JOINT_STEP = 0.06
"""rad: an arm action component of +/-1 moves that joint's target this far per step (1.44 rad/s)."""
LIFT_HEIGHT = 0.06
"""m the object must rise above its resting height for success."""
HOME_ARM_Q = np.array([-0.717, 0.452, 2.42, -0.735, -1.369, -1.391])
"""Arm joint angles at every reset: palm at (0.30, -0.10, 0.20) m, fingers forward, palm facing left."""
PLACEMENT_DRAWS = 100
"""Draws a reset may take to find a placement clear of the robot (about 1 in 10 is redrawn)."""
STATE_DIM, ACTION_DIM = 20, 8

_POS_BOUND, _Q_BOUND = 2.0, np.pi
_OBS_LOW = np.array(
    [-_Q_BOUND] * 6 + [-_POS_BOUND] * 3 + [-1.0] * 3 + [0.0, 0.0] + [-_POS_BOUND] * 3 + [-2 * _POS_BOUND] * 3,
    dtype=np.float32,
)
_OBS_HIGH = np.array(
    [_Q_BOUND] * 6 + [_POS_BOUND] * 3 + [1.0] * 3 + [1.0, 1.0] + [_POS_BOUND] * 3 + [2 * _POS_BOUND] * 3,
    dtype=np.float32,
)


class DexGraspEnv(gym.Env):
    """Grasp-and-lift with a 6-DoF arm and a 6-actuator hand; see docs/sim.md for every component."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": CONTROL_HZ}

    def __init__(
        self,
        task: str = "bottle",
        render_mode: str | None = None,
        reward: RewardConfig | dict[str, float] | None = None,
        noise_std: float = 0.003,
        dropout: float = 0.02,
        detector: ObjectDetector | None = None,
        lift_height: float = LIFT_HEIGHT,
        terminate_on_collision: bool = True,
        episode_steps: int = EPISODE_STEPS,
        task_options: dict[str, Any] | None = None,
    ) -> None:
        if task not in TASK_CLASSES:
            raise ValueError(f"Unknown task '{task}'. Available: {', '.join(TASK_CLASSES)}")
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"Unknown render_mode '{render_mode}'. Available: rgb_array")
        self.render_mode = render_mode
        self.reward_config = RewardConfig.from_options(reward)
        self.detector = detector or NoisyDetector(noise_std, dropout)
        self.lift_height, self.terminate_on_collision = lift_height, terminate_on_collision
        self.episode_steps = episode_steps
        self.observation_space = spaces.Box(_OBS_LOW, _OBS_HIGH, dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (ACTION_DIM,), dtype=np.float32)

        task_cls = TASK_CLASSES[task]
        with silenced((1,)):  # the native connect prints `argv[0]=`
            self.client = BulletClient(pb.DIRECT)
        c = self.client
        task_options = task_options or {}
        if task_cls.deformable_world(task_options):
            c.resetSimulation(c.RESET_USE_DEFORMABLE_WORLD)
        c.setGravity(0, 0, -9.81)
        physics = {"numSolverIterations": SOLVER_ITERATIONS} | task_cls.physics_options
        c.setPhysicsEngineParameter(fixedTimeStep=1.0 / PHYSICS_HZ, deterministicOverlappingPairs=1, **physics)
        self.table = self._load_table()
        self.robot = Robot(c)
        self.task = task_cls(c, **task_options)
        self.substeps = PHYSICS_HZ // CONTROL_HZ
        self.robot.reset_joints(HOME_ARM_Q)
        self._initial_state = c.saveState()
        self._t = 0
        self._touched = False

    def _load_table(self) -> int:
        c = self.client
        half = [0.45, 0.6, 0.02]
        col = c.createCollisionShape(c.GEOM_BOX, halfExtents=half)
        vis = c.createVisualShape(c.GEOM_BOX, halfExtents=half, rgbaColor=[0.72, 0.6, 0.45, 1])
        table = c.createMultiBody(0, col, vis, basePosition=[0.3, 0, -half[2]])
        c.changeDynamics(table, -1, lateralFriction=0.8)
        return table

    # -- Gymnasium API -------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        c = self.client
        c.restoreState(self._initial_state)
        self.robot.reset_joints(HOME_ARM_Q)
        pos = self._place_clear_of_robot()
        self._rest_z = pos[2]
        self._t, self._touched = 0, False
        self.target_state = self._target_state()
        state, palm, normal, obj = self._true_state()
        self._prev_dist = float(np.sum((state - self.target_state) ** 2))
        seen = self.detector.reset(obj, self.np_random)
        return self._observation(state, seen), {}

    def _place_clear_of_robot(self) -> np.ndarray:
        """Draw object poses until one leaves RESET_CLEARANCE to the robot at home; returns its position.

        A draw under the fingers of the home pose would start the episode with the object already pushed
        (bottle and drill: about 1 draw in 10; the scripted expert failed more than half of those and none of
        the others).
        The first clear draw is kept, so seeds whose first draw was clear give the same episode as before.
        """
        for _ in range(PLACEMENT_DRAWS):
            pos, quat = self.task.sample_pose(self.np_random)
            self.task.place(pos, quat)
            if self.task.gap_to(self.robot.body, RESET_CLEARANCE) >= RESET_CLEARANCE:
                return pos
        raise RuntimeError(f"No placement of task '{self.task.name}' clear of the robot in {PLACEMENT_DRAWS} draws.")

    def step(self, action: np.ndarray):
        a = _validate_action(action)
        q, _ = self.robot.joint_positions()
        targets = np.clip(q + a[:6] * MAX_JOINT_STEP, self.robot.arm_lower, self.robot.arm_upper)
        self.robot.command(targets, (a[6] + 1) / 2, (a[7] + 1) / 2)
        for _ in range(self.substeps):
            self.client.stepSimulation()
        self._t += 1

        state, palm, normal, obj = self._true_state()
        contacts = read_contacts(self.client, self.robot, self.task.body, self.table)
        lift = float(obj[2] - self._rest_z)
        events = detect_events(
            contacts,
            lift,
            self.lift_height,
            self._touched,
            self._t >= self.episode_steps,
            self.terminate_on_collision,
        )
        self._touched |= events.touching
        dist = float(np.sum((state - self.target_state) ** 2))
        terminated = events.success or (events.collision and self.terminate_on_collision)
        steps_held = self._steps_held() if terminated else 1
        terms = reward_terms(
            dist, self._prev_dist, events, cos_psi(normal, palm, obj), self.reward_config, steps_held
        )
        self._prev_dist = dist
        truncated = not terminated and self._t >= self.episode_steps
        obs = self._observation(state, self.detector.observe(obj, self.np_random))
        return obs, terms["reward/total"], terminated, truncated, _info(terms, events, lift)

    def _steps_held(self) -> int:
        """Steps an event that ends the episode at this step is charged for: the object stays lifted, the
        arm stopped (revision 4: a fixed count; revision 3: the steps the episode had left)."""
        cfg = self.reward_config
        if not cfg.hold_terminal_events:
            return 1
        return cfg.held_steps if cfg.held_steps is not None else self.episode_steps - self._t + 1

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        c = self.client
        view = c.computeViewMatrix([1.0, -0.75, 0.55], [0.4, 0.0, 0.08], [0, 0, 1])
        proj = c.computeProjectionMatrixFOV(45, 4 / 3, 0.05, 5.0)
        _, _, rgba, _, _ = c.getCameraImage(320, 240, view, proj, renderer=c.ER_TINY_RENDERER)
        return np.asarray(rgba, dtype=np.uint8).reshape(240, 320, 4)[:, :, :3]

    def close(self) -> None:
        if getattr(self, "client", None) is not None:
            self.client.disconnect()
            self.client = None

    # -- helpers other components use ----------------------------------------------------------------
    def action_from_targets(self, arm_joint_targets: np.ndarray, closure: float, opposition: float) -> np.ndarray:
        """The normalised 8-d action that moves toward joint targets with the given hand pose in [0, 1]."""
        inc = (np.asarray(arm_joint_targets, dtype=float) - self.robot.arm_joint_positions()) / MAX_JOINT_STEP
        hand = 2 * np.clip([closure, opposition], 0.0, 1.0) - 1
        return np.clip(np.concatenate([inc, hand]), -1.0, 1.0).astype(np.float32)

    def object_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """True object frame (pos, quat_xyzw) in the robot base frame."""
        return self.task.pose()

    def hand_state(self) -> np.ndarray:
        return self.robot.hand_state()

    def grasp_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Palm pose (pos, quat_xyzw) of the task's grasp for the object where it is now."""
        return self.task.grasp_pose(self.object_pose()[0])

    # -- state ---------------------------------------------------------------------------------------
    def _true_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(20-d noise-free state, palm centre, palm normal, object position)."""
        q, hand = self.robot.joint_positions()
        palm, quat = self.robot.end_effector_pose()
        normal = self.robot.palm_normal(quat)
        obj = self.task.pose()[0]
        return self._compose(q, palm, normal, hand, obj), palm, normal, obj

    def _compose(
        self, q: np.ndarray, palm: np.ndarray, normal: np.ndarray, hand: np.ndarray, obj: np.ndarray
    ) -> np.ndarray:
        frac = hand / self.robot.hand_upper
        return np.concatenate([q, palm, normal, [frac[1:].mean(), frac[0]], obj, obj - palm])

    def _observation(self, state: np.ndarray, seen_obj: np.ndarray) -> np.ndarray:
        obs = state.copy()
        obs[14:17] = seen_obj
        obs[17:20] = seen_obj - state[6:9]
        return np.clip(obs, _OBS_LOW, _OBS_HIGH).astype(np.float32)

    def _target_state(self) -> np.ndarray:
        """s_T: the grasp lifted by 2 * lift_height, closed hand, thumb opposed, object carried along."""
        obj = self.task.pose()[0]
        grasp_pos, grasp_quat = self.task.grasp_pose(obj)
        lift = np.array([0.0, 0.0, 2 * self.lift_height])
        q = self.robot.inverse_kinematics(grasp_pos + lift, grasp_quat, iterations=4)
        normal = self.robot.palm_normal(grasp_quat)
        return self._compose(q, grasp_pos + lift, normal, self.robot.hand_upper, obj + lift)


def _validate_action(action: np.ndarray) -> np.ndarray:
    a = np.asarray(action, dtype=np.float64)
    if a.shape != (ACTION_DIM,):
        raise ValueError(f"Action must have shape ({ACTION_DIM},), got {a.shape}.")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"Action must be finite, got {a.tolist()}.")
    return np.clip(a, -1.0, 1.0)


def _info(terms: dict[str, float], events: Events, lift: float) -> dict[str, Any]:
    return {
        **terms,
        "lift": lift,
        "success": events.success,
        "collision": events.collision,
        "contact": events.contact,
        "touching": events.touching,
        "lifted": events.lifted,
        "is_success": events.success,
    }
