"""The simulated robot a teleop episode drives: the sim env in-process, stepped at the control rate.

Only the freshest accepted hand frame is kept (never a queue). Each control step applies either the
retargeted command or a hold (clutch released, no fresh frame within the heartbeat, tracking lost, or a
frame whose geometry cannot drive the robot: `invalid_pose`, reported once per frame). A step that fails
for any other reason is logged and reported as `robot_failed`, and the robot stops stepping: the loop
never dies silently.
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from gateway.frames import Calibration, to_base
from gateway.joints import PALM, TRACKED, WRIST
from gateway.protocol import HEARTBEAT_TIMEOUT_S
from gateway.recorder import EpisodeRecorder
from gateway.retarget import Retargeter, UnusablePose, hand_command

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class FreshFrame:
    """The control hand of the newest non-stale frame: canonical rows in the client frame."""

    rows: np.ndarray
    flags: np.ndarray
    t_server_ns: int
    frame: str = "openxr"
    calibration: Calibration = Calibration.default()
    seq: int | None = None

    def base_rows(self) -> np.ndarray:
        """The rows in the robot base frame (converted only for the frame that drives a step)."""
        with np.errstate(over="ignore", invalid="ignore"):  # huge finite joints: hand_command rejects the result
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
        self.done = False  # the sim episode ended (terminated or truncated)
        self.failed = False  # a step raised: reported once, no more steps
        self._stopped = False  # close() was called
        self._reported_seq: int | None = None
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
        while not self._finished:
            await asyncio.sleep(max(0.0, next_t - time.monotonic()))
            next_t += period
            await self.step(now_ns=self.clock())

    @property
    def _finished(self) -> bool:
        return self.done or self.failed or self._stopped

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
        """One control step: command or hold, physics, record, emit `robot_state` (never raises)."""
        async with self._lock:
            if self._finished:  # `done` is only written below, so a close() during a step is never undone
                return
            try:
                await self._step(now_ns)
            except Exception:  # noqa: BLE001 - reported to the client and logged, never a silent stop
                log.exception("robot step %d of a %s episode failed", self.step_index, self.control)
                self.failed = True
                self.emit({"type": "error", "code": "robot_failed", "seq": None,
                           "message": "the robot stopped after a failed control step; see the gateway log"})

    async def _step(self, now_ns: int | None) -> None:
        hold = self._hold_reason(now_ns)
        action = None
        if hold is None:
            try:
                action = self.retargeter.action(hand_command(self.latest.base_rows()))
            except UnusablePose as exc:
                hold = "invalid_pose"
                self._report_invalid(str(exc))
        if action is None:
            action = self.retargeter.hold_action()
        state = self.obs
        obs, reward, terminated, truncated, info = await asyncio.to_thread(self.env.step, action)
        t_ns = self.clock()
        self.obs, self.done = obs, bool(terminated or truncated)
        self.recorder.add_step(state=state, next_state=obs, action=action, reward=float(reward), done=self.done,
                               info=info, t_server_ns=t_ns, timestamp=self.step_index / self.control_hz,
                               extra_events={"clutch": self.clutch, "hold": hold is not None})
        self.step_index += 1
        self.emit(self._robot_state(action, float(reward), info, hold, t_ns))

    def _report_invalid(self, reason: str) -> None:
        """One `invalid_pose` error per offending frame (realtime may hold on the same frame for several steps)."""
        seq = self.latest.seq
        if seq is None or seq != self._reported_seq:
            self._reported_seq = seq
            self.emit({"type": "error", "code": "invalid_pose", "seq": seq,
                       "message": f"{reason}; the robot holds until a usable frame"})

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
        """Stop stepping (a step in flight completes first) and release the physics client."""
        self._stopped = True
        if self._task is not None:
            if not self._lock.locked():  # between steps (sleeping): nothing in flight, stop at once
                self._task.cancel()
            await asyncio.wait([self._task])  # a step in flight completes first: never cancelled mid-physics
        async with self._lock:
            self.env.close()
