"""Simulated headset -> gateway -> simulated robot -> saved dataset, over a real WebSocket on loopback."""

from __future__ import annotations

import asyncio
import socket
from pathlib import Path

import pytest

from gateway.calibration_store import CalibrationStore
from gateway.headset import Faults, Headset, HeadsetOptions
from gateway.server import serve_gateway


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


async def with_gateway(tmp_path: Path, client):  # noqa: ANN001, ANN201
    """Run `client(url)` against an in-process gateway."""
    port, stop = free_port(), asyncio.Event()
    server = asyncio.create_task(serve_gateway("127.0.0.1", port, CalibrationStore(tmp_path / "cal.json"), stop))
    await asyncio.sleep(0.2)
    try:
        return await client(f"ws://127.0.0.1:{port}")
    finally:
        stop.set()
        await server


@pytest.mark.parametrize(("fast", "faults", "frame", "joint_set"), [
    (True, Faults(), "openxr", "openxr26"),
    (True, Faults(jitter_s=0.01, drop=0.05, reorder=0.05, tracking_loss=0.1), "unity", "mrtk2"),
    (False, Faults(jitter_s=0.01, drop=0.02), "openxr", "webxr25"),
], ids=["fast-clean", "fast-faults-unity-mrtk2", "realtime-webxr25"])
def test_sim_headset_records_successful_demos(dexlab_env, make_token, tmp_path: Path, fast: bool, faults: Faults,
                                             frame: str, joint_set: str) -> None:  # noqa: ANN001
    token = make_token("write")
    opts = HeadsetOptions(url="", token=token, task="bottle", dataset="e2e", episodes=2 if fast else 1, fast=fast,
                          faults=faults, frame=frame, joint_set=joint_set,
                          encoding="json" if frame == "unity" else "msgpack")

    async def client(url: str):  # noqa: ANN202
        opts.url = url
        return await Headset(opts).run()

    summary = asyncio.run(with_gateway(tmp_path, client))
    assert summary.success_rate == 1.0, summary

    from backend.db.engine import session_scope
    from backend.store.episodes import load_episode_arrays, select_training_episodes

    with session_scope() as session:
        episodes = select_training_episodes(session, "e2e")
        assert len(episodes) == opts.episodes and all(e.sim_success for e in episodes)
        arrays = load_episode_arrays(session, [episodes[0].id])[episodes[0].id]
    steps = episodes[0].num_steps
    assert arrays["observation.state"].shape == (steps, 20) and arrays["action"].shape == (steps, 8)
    assert arrays["next.success"][-1] and arrays["next.done"][-1]
    # the state after each step: the next step's state, and for the last step the true final state
    assert (arrays["next.observation.state"][:-1] == arrays["observation.state"][1:]).all()
    assert (arrays["next.observation.state"][-1] != arrays["observation.state"][-1]).any()
    assert arrays["hand.right.joints"].shape[1:] == (26, 8)
    assert (arrays["hand.seq"][1:] > arrays["hand.seq"][:-1]).all()  # no duplicates, no reordering


def test_sim_headset_reports_a_gateway_that_closes_mid_session(dexlab_env, make_token, tmp_path: Path) -> None:  # noqa: ANN001
    """The gateway going away mid-stream is a clear GatewayClosed with its close code, not a timeout."""
    from gateway.headset import GatewayClosed

    opts = HeadsetOptions(url="", token=make_token("write"), task="bottle", dataset="closed", episodes=50)

    async def scenario() -> tuple[BaseException | None, float]:
        port, stop = free_port(), asyncio.Event()
        server = asyncio.create_task(serve_gateway("127.0.0.1", port, CalibrationStore(tmp_path / "c.json"), stop))
        await asyncio.sleep(0.2)
        opts.url = f"ws://127.0.0.1:{port}"
        headset = asyncio.create_task(Headset(opts).run())
        await asyncio.sleep(2.0)  # mid-episode
        stop.set()
        t0 = asyncio.get_running_loop().time()
        try:
            await asyncio.wait_for(headset, 8)
            raised = None
        except GatewayClosed as exc:
            raised = exc
        await server
        return raised, asyncio.get_running_loop().time() - t0

    raised, seconds = asyncio.run(scenario())
    assert isinstance(raised, GatewayClosed) and "1001" in str(raised), raised
    assert seconds < 5  # not the 10-s robot_state timeout
