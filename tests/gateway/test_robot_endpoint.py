"""The robot endpoint: auth, streaming state from commands, policy loading and evaluation episodes."""

from __future__ import annotations

import asyncio
import base64
import hashlib
import json

import torch
from websockets.asyncio.client import connect

from tests.gateway.test_end_to_end import free_port
from worker.robot.server import serve_robot


async def _session(token: str, script):  # noqa: ANN001, ANN202
    port, stop = free_port(), asyncio.Event()
    server = asyncio.create_task(serve_robot("127.0.0.1", port, "bottle", stop))
    await asyncio.sleep(1.0)
    try:
        async with connect(f"ws://127.0.0.1:{port}/v1/robot",
                           additional_headers={"Authorization": f"Bearer {token}"}) as ws:
            async def ask(msg: dict, until: str) -> list[dict]:
                await ws.send(json.dumps(msg))
                got = []
                while True:
                    got.append(json.loads(await asyncio.wait_for(ws.recv(), 30)))
                    if got[-1]["type"] in (until, "error"):
                        return got
            return await script(ask)
    finally:
        stop.set()
        await server


def _policy() -> tuple[str, dict, str]:
    from worker.learn.policy import export_policy

    torch.manual_seed(0)
    layers = [(torch.randn(16, 20) * 0.1, torch.zeros(16)), (torch.randn(8, 16) * 0.1, torch.zeros(8))]
    weights, config = export_policy(layers, algorithm="bc", output="tanh")
    return base64.b64encode(weights).decode(), config, hashlib.sha256(weights).hexdigest()


def test_robot_streams_state_and_evaluates_a_policy(dexlab_env, make_token) -> None:  # noqa: ANN001
    token = make_token("write")
    weights, config, sha = _policy()

    async def script(ask):  # noqa: ANN001, ANN202
        assert (await ask({"type": "hello", "protocol": "1.0"}, "welcome"))[-1]["control_hz"] == 24
        states = await ask({"type": "reset", "seed": 3}, "robot_state")
        assert states[-1]["step"] == 0 and len(states[-1]["obs"]) == 20
        await ask({"type": "command", "action": [0.5] + [0.0] * 7}, "robot_state")
        moved = (await ask({"type": "status"}, "robot_state"))[-1]
        assert moved["step"] >= 1
        bad = await ask({"type": "load_policy", "weights_b64": weights, "config": config, "sha256": "0" * 64}, "x")
        assert bad[-1]["code"] == "sha256_mismatch"
        ok = await ask({"type": "load_policy", "weights_b64": weights, "config": config, "sha256": sha},
                       "policy_loaded")
        assert ok[-1]["ok"] and ok[-1]["sha256"] == sha
        run = await ask({"type": "run_episodes", "n": 2, "seed": 42}, "run_summary")
        results = [m for m in run if m["type"] == "episode_result"]
        assert [r["seed"] for r in results] == [42, 43] and run[-1]["n"] == 2
        assert 0.0 <= run[-1]["success_rate"] <= 1.0
        status = await ask({"type": "status"}, "status")
        assert status[-1]["policy_sha256"] == sha

    asyncio.run(_session(token, script))


def test_robot_refuses_a_wrong_token(dexlab_env) -> None:  # noqa: ANN001
    async def script(ask):  # noqa: ANN001, ANN202
        assert (await ask({"type": "hello", "protocol": "1.0"}, "welcome"))[-1]["code"] == "unauthorized"

    asyncio.run(_session("dxl_wrong", script))
