"""The simulated robot a teleop episode drives: the sim env in-process, stepped at the control rate.

Only the freshest accepted hand frame is kept (never a queue). Each control step applies either the
retargeted command or a hold (clutch released, no fresh frame within the heartbeat, tracking lost).
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from gateway.frames import Calibration, to_base
from gateway.joints import PALM, TRACKED, WRIST
from gateway.protocol import HEARTBEAT_TIMEOUT_S
from gateway.recorder import EpisodeRecorder
from gateway.retarget import Retargeter, hand_command


@dataclass(frozen=True)
class FreshFrame:
    """The control hand of the newest non-stale frame: canonical rows in the client frame."""

    rows: np.ndarray
    flags: np.ndarray
    t_server_ns: int
    frame: str = "openxr"
    calibration: Calibration = Calibration.default()

    def base_rows(self) -> np.ndarray:
        """The rows in the robot base frame (converted only for the frame that drives a step)."""
        return to_base(self.frame, self.rows, self.calibration)


class RobotSession:
    """One episode's sim env + retargeter; `emit` gets each `robot_state` message (a dict)."""

    def __init__(self, task: str, seed: int, control: str, frames_per_step: int, recorder: EpisodeRecorder,
                 emit: Callable[[dict[str, Any]], None], clock: Callable[[], int] = time.time_ns) -> None:
        import worker.sim
        from worker.sim.env import CONTROL_HZ

        self.env = worker.sim.make_env(task)
        self.control_hz = float(CONTROL_HZ)
        self.seed, self.control, self.frames_per_step = seed, control, frames_per_step
        self.recorder, self.emit, self.clock = recorder, emit, clock
        self.retargeter = Retargeter(self.env.unwrapped)
        self.obs, _ = self.env.reset(seed=seed)
        self.latest: FreshFrame | None = None
        self.clutch = False
        self.done = False
        self.step_index = 0
        self._frames_seen = 0
        self._task: asyncio.Task[None] | None = None
        self._lock = asyncio.Lock()

    def start(self) -> None:
        """Begin stepping at the control rate (real-time mode)."""
        if self.control == "realtime":
            self._task = asyncio.create_task(self._run())

    async def offer(self, frame: FreshFrame | None) -> None:
        """A newly accepted frame (None when stale: it counts for lock-step but never drives the robot)."""
        if frame is not None:
            self.latest = frame
        self._frames_seen += 1
        if self.control == "lockstep" and self._frames_seen % self.frames_per_step == 0:
            await self.step(now_ns=None)

    def set_clutch(self, engaged: bool) -> None:
        if engaged and not self.clutch:
            self.retargeter.reset_reference()
        self.clutch = engaged

    async def _run(self) -> None:
        period = 1.0 / self.control_hz
        next_t = time.monotonic() + period
        while not self.done:
            await asyncio.sleep(max(0.0, next_t - time.monotonic()))
            next_t += period
            await self.step(now_ns=self.clock())

    def _hold_reason(self, now_ns: int | None) -> str | None:
        if not self.clutch:
            return "clutch"
        if self.latest is None:
            return "no_frame"
        if now_ns is not None and now_ns - self.latest.t_server_ns > HEARTBEAT_TIMEOUT_S * 1e9:
            return "heartbeat"
        if (self.latest.flags[[PALM, WRIST]] & TRACKED != TRACKED).any():
            return "tracking"
        return None

    async def step(self, now_ns: int | None) -> None:
        """One control step: command or hold, physics, record, emit `robot_state`."""
        async with self._lock:
            if self.done:
                return
            hold = self._hold_reason(now_ns)
            if hold:
                action = self.retargeter.hold_action()
            else:
                action = self.retargeter.action(hand_command(self.latest.base_rows()))
            state = self.obs
            obs, reward, terminated, truncated, info = await asyncio.to_thread(self.env.step, action)
            t_ns = self.clock()
            self.obs, self.done = obs, bool(terminated or truncated)
            self.recorder.add_step(state=state, next_state=obs, action=action, reward=float(reward), done=self.done,
                                   info=info, t_server_ns=t_ns, timestamp=self.step_index / self.control_hz,
                                   extra_events={"clutch": self.clutch, "hold": hold is not None})
            self.step_index += 1
            self.emit(self._robot_state(action, float(reward), info, hold, t_ns))

    def _robot_state(self, action: np.ndarray, reward: float, info: dict[str, Any], hold: str | None,
                     t_ns: int) -> dict[str, Any]:
        env = self.env.unwrapped
        arm_q, hand = env.robot.joint_positions()
        ee_p, ee_q = env.robot.end_effector_pose()
        obj_p, obj_q = env.object_pose()
        return {"type": "robot_state", "step": self.step_index - 1, "t_server_ns": t_ns,
                "arm_q": arm_q.tolist(), "ee": {"p": list(map(float, ee_p)), "q": list(map(float, ee_q))},
                "hand": hand.tolist(), "object": {"p": list(map(float, obj_p)), "q": list(map(float, obj_q))},
                "action": [float(a) for a in action], "reward": reward,
                "events": {k: bool(info.get(k, False)) for k in ("success", "collision", "contact")},
                "hold": hold, "done": self.done}

    async def close(self) -> None:
        """Stop stepping and release the physics client."""
        self.done = True
        if self._task is not None:
            await self._task  # ends within one control period; never cancelled mid-physics
        async with self._lock:
            self.env.close()
