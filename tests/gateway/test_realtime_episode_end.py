"""`end_episode` in realtime control ends the episode at once, even with a robot step in flight."""

from __future__ import annotations

import asyncio
import json
import threading
import time

from gateway.robot_session import RobotSession
from tests.gateway.helpers import Harness, clear_frame, hello, run

START = {"type": "start_episode", "dataset": "rt", "task": "bottle", "control": "realtime"}


def _types(messages: list[dict]) -> list[str]:
    return [m["type"] for m in messages]


async def _episode_with_end_during_a_step(h: Harness, seq: int, in_step: threading.Event) -> tuple[int, list[dict]]:
    """One realtime episode: stream until a few robot steps ran, then send end_episode + ping mid-step."""
    start = len(h.sent)
    await h.feed(START, {"type": "clutch", "engaged": True})
    while sum(m["type"] == "robot_state" for m in h.sent[start:]) < 3:
        seq += 1
        await h.conn.receive(json.dumps(clear_frame(seq)))
        await asyncio.sleep(0.01)
    in_step.clear()
    await asyncio.wait_for(asyncio.to_thread(in_step.wait), 30)  # a physics step is running in its thread now
    await h.conn.receive(json.dumps({"type": "end_episode"}))
    await h.conn.receive(json.dumps({"type": "ping"}))
    await asyncio.wait_for(h.conn.settled(), 30)
    await h.conn.flush()
    return seq, h.sent[start:]


def test_end_episode_while_a_step_is_in_flight_ends_it_at_once(dexlab_env, monkeypatch) -> None:  # noqa: ANN001
    """20 back-to-back realtime episodes, each ended while env.step runs: none runs on to the step limit."""
    in_step = threading.Event()
    original_step = RobotSession.step

    async def step(self: RobotSession, now_ns: int | None) -> None:
        env_step = self.env.step

        def marked(action):  # noqa: ANN001, ANN202
            in_step.set()
            time.sleep(0.02)  # keep the step in flight while end_episode arrives
            return env_step(action)

        self.env.step = marked
        try:
            await original_step(self, now_ns)
        finally:
            self.env.step = env_step

    monkeypatch.setattr(RobotSession, "step", step)

    async def scenario() -> None:
        h = Harness()
        await h.feed(hello())
        seq = 0
        for _ in range(20):
            seq, messages = await _episode_with_end_during_a_step(h, seq, in_step)
            states = [m for m in messages if m["type"] == "robot_state"]
            saved = [m for m in messages if m["type"] == "episode_saved"]
            assert len(saved) == 1 and saved[0]["status"] == "complete", _types(messages)
            # an ignored end_episode runs on to the sim's 100-step limit; a starved machine may add catch-up steps
            assert saved[0]["steps"] == len(states) < 100, (saved[0], len(states))
            assert not any(s["done"] for s in states)
            after_end = _types(messages)[_types(messages).index("pong"):]
            assert "robot_state" not in after_end, after_end  # nothing stepped after end_episode returned
            assert h.conn.episode is None and h.errors() == []

    run(scenario())


def test_back_to_back_realtime_episodes_end_promptly(dexlab_env) -> None:  # noqa: ANN001
    """Natural timing, repeated: every episode's recorded steps are exactly the robot states streamed."""
    async def scenario() -> None:
        h = Harness()
        await h.feed(hello())
        seq = 0
        for _ in range(20):
            start = len(h.sent)
            await h.feed(START, {"type": "clutch", "engaged": True})
            for _ in range(6):
                seq += 1
                await h.conn.receive(json.dumps(clear_frame(seq)))
                await asyncio.sleep(0.02)
            replies = await h.feed({"type": "end_episode"}, {"type": "ping"})
            messages = h.sent[start:]
            saved = [m for m in replies if m["type"] == "episode_saved"]
            states = [m for m in messages if m["type"] == "robot_state"]
            assert len(saved) == 1 and saved[0]["steps"] == len(states) < 100, (saved, len(states))
            assert not any(s["done"] for s in states)
            assert "robot_state" not in _types(replies)[_types(replies).index("pong"):]

    run(scenario())


def test_a_failing_robot_step_is_reported_and_the_episode_still_saves(dexlab_env, monkeypatch) -> None:  # noqa: ANN001
    """A step that raises (a physics fault) is `robot_failed`, once; frames go on being recorded."""
    original_step = RobotSession._step

    async def failing(self: RobotSession, now_ns: int | None) -> None:
        if self.step_index == 2:
            raise RuntimeError("physics fault")
        await original_step(self, now_ns)

    monkeypatch.setattr(RobotSession, "_step", failing)

    async def scenario() -> None:
        h = Harness()
        await h.feed(hello(), START, {"type": "clutch", "engaged": True})
        for seq in range(1, 16):
            await h.conn.receive(json.dumps(clear_frame(seq)))
            await asyncio.sleep(0.03)
        replies = await h.feed({"type": "end_episode"})
        assert h.errors() == ["robot_failed"]
        assert [m["step"] for m in h.sent if m["type"] == "robot_state"] == [0, 1]
        assert replies[-1]["type"] == "episode_saved" and replies[-1]["steps"] == 2
        assert replies[-1]["hand_frames"] == 15

    run(scenario())
