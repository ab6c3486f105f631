"""Simulated headset: the scripted expert's wrist targets as 26-joint OpenXR hands, streamed like a client.

The headset keeps a shadow copy of the sim, seeded like the gateway's and stepped with the actions the
gateway reports in `robot_state`, so the expert plans from exactly the state the robot is in (as an
operator watching the AR overlay would). In real time it follows the gateway's flow control
(docs/protocol.md 1.10, gateway/backoff.py): late acks and `frames_dropped` make it skip tracking frames.
"""

from __future__ import annotations

import asyncio
import json
import random
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import msgpack
import numpy as np
from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed

from gateway.backoff import SendRate
from gateway.frames import OPENXR_TO_BASE, Calibration, unity_to_openxr
from gateway.hand_model import hand_rows
from gateway.joints import from_openxr26
from gateway.protocol import PATH, PROTOCOL_VERSION
from gateway.retarget import ee_to_palm_joint

# Where this simulated operator stands: headset world origin 0.9 m below and 0.3 m behind the robot base,
# turned 5 degrees; the gateway is told through `calibrate`.
_YAW = np.radians(5.0)
_YAW_R = np.array([[np.cos(_YAW), -np.sin(_YAW), 0], [np.sin(_YAW), np.cos(_YAW), 0], [0, 0, 1]])
SIM_CALIBRATION = Calibration(_YAW_R @ OPENXR_TO_BASE, np.array([-0.3, 0.05, -0.9]))


@dataclass
class Faults:
    """Realistic stream faults: send jitter (s), drop and reorder probabilities, tracking-loss bursts per s."""

    jitter_s: float = 0.0
    drop: float = 0.0
    reorder: float = 0.0
    tracking_loss: float = 0.0
    tremor_m: float = 0.0005


@dataclass
class HeadsetOptions:
    url: str
    token: str
    task: str
    dataset: str
    episodes: int = 15
    rate_hz: float = 60.0
    fast: bool = False
    seed: int = 0
    spread: bool = False
    """Pick the episodes' reset seeds so the object placements cover the workspace (gateway.placements)."""
    encoding: str = "msgpack"
    joint_set: str = "openxr26"
    frame: str = "openxr"
    faults: Faults = field(default_factory=Faults)


@dataclass
class EpisodeResult:
    episode_id: int
    steps: int
    hand_frames: int
    success: bool
    label: str


@dataclass
class Summary:
    results: list[EpisodeResult] = field(default_factory=list)
    frames_sent: int = 0
    frames_shed: int = 0  # tracking frames not sent because the gateway said it was behind
    frames_dropped: int = 0  # frames the gateway reported dropped (`frames_dropped`)
    errors: Counter = field(default_factory=Counter)
    seconds: float = 0.0

    @property
    def success_rate(self) -> float:
        return sum(r.success for r in self.results) / max(len(self.results), 1)


class GatewayClosed(ConnectionError):
    """The gateway closed the connection mid-session (its close code and reason are in the message)."""


class _Client:
    """Socket + decoding + a mailbox of server messages by type."""

    def __init__(self, ws: Any, binary: bool, summary: Summary, rate_hz: float) -> None:
        self.ws, self.binary, self.summary = ws, binary, summary
        self.send_rate = SendRate(rate_hz)
        self.inbox: asyncio.Queue[dict[str, Any]] = asyncio.Queue()
        self.reader = asyncio.create_task(self._read())

    async def _read(self) -> None:
        try:
            async for raw in self.ws:
                msg = msgpack.unpackb(raw) if isinstance(raw, bytes) else json.loads(raw)
                kind = msg["type"]
                if kind == "ack":
                    self.send_rate.ack(msg.get("age_ms"), time.monotonic())
                elif kind == "frames_dropped":
                    self.summary.frames_dropped += msg["count"]
                    self.send_rate.dropped(time.monotonic())
                elif kind == "error":
                    self.summary.errors[msg["code"]] += 1
                else:
                    await self.inbox.put(msg)
        except ConnectionClosed:
            pass
        await self.inbox.put({"type": "_closed", "code": self.ws.close_code or 1006,
                              "reason": self.ws.close_reason or "connection lost"})

    async def send(self, msg: dict[str, Any]) -> None:
        await self.ws.send(msgpack.packb(msg) if self.binary else json.dumps(msg))

    async def expect(self, kind: str, timeout: float = 30.0) -> dict[str, Any]:
        deadline = time.monotonic() + timeout
        while True:
            msg = await asyncio.wait_for(self.inbox.get(), max(0.01, deadline - time.monotonic()))
            if msg["type"] == kind:
                return msg
            if msg["type"] == "_closed":
                self.inbox.put_nowait(msg)  # every later wait fails the same way
                raise GatewayClosed(f"gateway closed the connection: {msg['code']} {msg['reason']}".strip())


class _Operator:
    """Shadow sim + expert -> the current hand pose; `observe` consumes one `robot_state`."""

    def __init__(self, task: str, seed: int, opts: HeadsetOptions, rng: random.Random) -> None:
        import worker.sim
        from worker.sim.expert import ScriptedExpert

        self.env = worker.sim.make_env(task)
        self.env.reset(seed=seed)
        self.expert = ScriptedExpert(self.env)
        self.opts, self.rng = opts, rng
        self.done, self.success, self.step = False, False, 0
        self.inverse = SIM_CALIBRATION.inverse()
        self.lost_until = 0.0

    def observe(self, state: dict[str, Any]) -> None:
        if state["step"] != self.step:
            raise RuntimeError(f"robot_state step {state['step']} but the shadow sim is at {self.step}")
        _, _, terminated, truncated, info = self.env.step(np.asarray(state["action"], dtype=np.float32))
        self.step += 1
        if state["hold"] is None:
            self.expert.advance()
        self.done, self.success = state["done"], bool(state["events"]["success"])

    def joints(self, now: float) -> list[dict[str, Any]]:
        """The hand for the expert's current target; `now` (s of stream time) drives tracking-loss bursts."""
        target = self.expert.wrist_target()
        pos, quat = ee_to_palm_joint(target.position, target.quaternion_xyzw)
        pos = pos + np.array([self.rng.gauss(0, self.opts.faults.tremor_m) for _ in range(3)])
        rows = self.inverse.apply(hand_rows(pos, quat, target.closure, target.opposition))
        if self.opts.frame == "unity":
            rows = unity_to_openxr(rows)
        rows = from_openxr26(self.opts.joint_set, rows)
        f = self.opts.faults
        if now >= self.lost_until and self.rng.random() < f.tracking_loss / self.opts.rate_hz:
            self.lost_until = now + self.rng.uniform(0.2, 0.5)
        flags = 0 if now < self.lost_until else 15
        return [{"p": r[:3].tolist(), "q": r[3:7].tolist(), "r": float(r[7]), "flags": flags} for r in rows]

    def close(self) -> None:
        self.env.close()


class Headset:
    """One connected simulated headset recording `episodes` demonstrations."""

    def __init__(self, opts: HeadsetOptions, on_episode: Callable[[EpisodeResult], None] | None = None) -> None:
        self.opts, self.on_episode = opts, on_episode or (lambda _r: None)
        self.rng = random.Random(opts.seed)
        self.summary = Summary()
        self.seq = 0
        self.frame_dt = 1.0 / opts.rate_hz

    def _frame(self, joints: list[dict[str, Any]]) -> dict[str, Any]:
        self.seq += 1
        return {"type": "hand_frame", "seq": self.seq, "t_client_ns": time.time_ns(),
                "hands": {"right": {"joints": joints}}}

    async def _send_frame(self, client: _Client, op: _Operator, pending: list[dict[str, Any]]) -> int:
        """Send the next frame through the fault model (drop, reorder, jitter); returns frames sent."""
        f = self.opts.faults
        frame = self._frame(op.joints(self.seq * self.frame_dt))  # fault timeline in stream time
        if self.rng.random() < f.drop:
            return 0
        if not pending and self.rng.random() < f.reorder:
            pending.append(frame)  # goes out after the next one
            return 0
        if f.jitter_s:
            await asyncio.sleep(self.rng.uniform(0, f.jitter_s))
        for msg in (frame, *pending):
            await client.send(msg)
        sent = 1 + len(pending)
        self.summary.frames_sent += sent
        pending.clear()
        return sent

    async def run(self) -> Summary:
        o = self.opts
        start = time.monotonic()
        url = o.url.rstrip("/") + PATH
        async with connect(url, additional_headers={"Authorization": f"Bearer {o.token}"}, max_size=2**22,
                           compression=None) as ws:
            client = _Client(ws, o.encoding == "msgpack", self.summary, o.rate_hz)
            await client.send({"type": "hello", "protocol": PROTOCOL_VERSION, "device": "sim-headset",
                               "joint_set": o.joint_set, "frame": o.frame, "rate_hz": o.rate_hz})
            await client.expect("welcome")
            await client.send({"type": "calibrate", "transform": SIM_CALIBRATION.as_pose()})
            await client.expect("calibrated")
            for episode_seed in self.episode_seeds():
                result = await self._episode(client, episode_seed)
                self.summary.results.append(result)
                self.on_episode(result)
            client.reader.cancel()
        self.summary.seconds = time.monotonic() - start
        return self.summary

    def episode_seeds(self) -> list[int]:
        """Reset seeds of the episodes to record: consecutive from seed * 1000, or spread over the workspace."""
        o = self.opts
        if o.spread:
            from gateway.placements import spread_seeds

            return spread_seeds(o.task, o.seed * 1000, o.episodes)
        return [o.seed * 1000 + k for k in range(o.episodes)]

    async def _episode(self, client: _Client, seed: int) -> EpisodeResult:
        o = self.opts
        await client.send({"type": "start_episode", "dataset": o.dataset, "task": o.task, "seed": seed,
                           "notes": "sim-headset", "control": "lockstep" if o.fast else "realtime"})
        started = await client.expect("episode_started")
        self.frame_dt = 1.0 / (started["control_hz"] if o.fast else o.rate_hz)  # lock-step: one frame per step
        op = await asyncio.to_thread(_Operator, o.task, started["seed"], o, self.rng)
        try:
            await client.send({"type": "clutch", "engaged": True})
            await (self._lockstep(client, op) if o.fast else self._realtime(client, op))
        finally:
            op.close()
        label = "success" if op.success else "failure"
        await client.send({"type": "label", "label": label})
        await client.send({"type": "end_episode"})
        saved = await client.expect("episode_saved")
        return EpisodeResult(saved["episode_id"], saved["steps"], saved["hand_frames"], op.success, label)

    async def _lockstep(self, client: _Client, op: _Operator) -> None:
        pending: list[dict[str, Any]] = []
        while not op.done:
            if not await self._send_frame(client, op, pending):
                continue
            try:
                op.observe(await client.expect("robot_state", timeout=0.5))
            except TimeoutError:
                continue  # that frame was dropped or rejected: send a fresh one

    async def _stream(self, client: _Client, op: _Operator) -> None:
        """One tracking frame per period until the episode is done; those flow control skips still count in seq."""
        period, next_t, pending = 1.0 / self.opts.rate_hz, time.monotonic(), []
        while not op.done:
            if client.send_rate.send():
                await self._send_frame(client, op, pending)
            else:
                self.seq += 1
                self.summary.frames_shed += 1
            next_t += period
            await asyncio.sleep(max(0.0, next_t - time.monotonic()))

    async def _realtime(self, client: _Client, op: _Operator) -> None:
        sender = asyncio.create_task(self._stream(client, op))
        try:
            while not op.done:
                op.observe(await client.expect("robot_state", timeout=10))
        finally:
            sender.cancel()
