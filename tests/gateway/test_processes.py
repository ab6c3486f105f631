"""`dexlab gateway` and `dexlab robot` as processes: clean exit on SIGTERM, one clear line on a taken port."""

from __future__ import annotations

import socket
from pathlib import Path

import pytest

from tests.gateway.test_end_to_end import free_port
from tests.utils.processes import dexlab_process, stop_process, wait_for


def _listening(port: int) -> bool:
    with socket.socket() as s:
        return s.connect_ex(("127.0.0.1", port)) == 0


@pytest.mark.parametrize(("command", "setting"), [(["gateway"], "GATEWAY_PORT"), (["robot", "--task", "bottle"],
                                                                                   "ROBOT_PORT")])
def test_service_stops_cleanly_and_refuses_a_taken_port(dexlab_env, tmp_path: Path, command: list[str],
                                                        setting: str) -> None:  # noqa: ANN001
    port = free_port()
    env = {**dexlab_env, f"DEXLAB_{setting}": str(port)}
    proc = dexlab_process(command, env, tmp_path / "first.log")
    wait_for(lambda: _listening(port) or proc.poll() is not None, timeout=60, what=f"{command[0]} to listen")
    second = dexlab_process(command, env, tmp_path / "second.log")
    assert second.wait(timeout=60) == 2
    lines = (tmp_path / "second.log").read_text().strip().splitlines()
    assert lines[-1].startswith(f"error: DEXLAB_{setting}: port {port}") and "already in use" in lines[-1]
    assert stop_process(proc) == 0, (tmp_path / "first.log").read_text()


def _children(pid: int) -> list[int]:
    return [int(c) for c in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]


def test_gateway_workers_share_the_port_and_stop_cleanly(dexlab_env, make_token, tmp_path: Path) -> None:  # noqa: ANN001
    import asyncio
    import json
    import os

    from websockets.asyncio.client import connect

    port, token = free_port(), make_token("write")
    env = {**dexlab_env, "DEXLAB_GATEWAY_PORT": str(port)}
    proc = dexlab_process(["gateway", "--workers", "2"], env, tmp_path / "gateway.log")
    wait_for(lambda: len(_children(proc.pid)) == 2 or proc.poll() is not None, timeout=30, what="2 workers")
    workers = _children(proc.pid)
    wait_for(lambda: _listening(port) or proc.poll() is not None, timeout=60, what="gateway to listen")

    async def session(k: int) -> tuple[str, str]:
        async with connect(f"ws://127.0.0.1:{port}/v1/teleop",
                           additional_headers={"Authorization": f"Bearer {token}"}) as ws:
            await ws.send(json.dumps({"type": "hello", "protocol": "1.0", "device": f"w-{k}",
                                      "joint_set": "openxr26", "frame": "openxr", "rate_hz": 60}))
            welcome = json.loads(await ws.recv())
            await ws.send(json.dumps({"type": "ping"}))
            return welcome["type"], json.loads(await ws.recv())["type"]

    async def sessions() -> list[tuple[str, str]]:
        return await asyncio.gather(*(session(k) for k in range(8)))

    assert asyncio.run(sessions()) == [("welcome", "pong")] * 8
    second = dexlab_process(["gateway", "--workers", "2"], env, tmp_path / "second.log")
    assert second.wait(timeout=60) == 2  # the port is taken, even though the workers use SO_REUSEPORT
    assert stop_process(proc) == 0, (tmp_path / "gateway.log").read_text()
    for pid in workers:
        wait_for(lambda pid=pid: not os.path.exists(f"/proc/{pid}"), timeout=10, what=f"worker {pid} to exit")


def test_supervisor_sigterm_alone_stops_its_workers(dexlab_env, tmp_path: Path) -> None:  # noqa: ANN001
    import os
    import signal

    port = free_port()
    proc = dexlab_process(["gateway", "--workers", "2"], {**dexlab_env, "DEXLAB_GATEWAY_PORT": str(port)},
                          tmp_path / "gateway.log")
    wait_for(lambda: len(_children(proc.pid)) == 2 or proc.poll() is not None, timeout=30, what="2 workers")
    workers = _children(proc.pid)
    wait_for(lambda: _listening(port) or proc.poll() is not None, timeout=60, what="gateway to listen")
    os.kill(proc.pid, signal.SIGTERM)  # only the supervisor, not its process group
    assert proc.wait(timeout=30) == 0, (tmp_path / "gateway.log").read_text()
    for pid in workers:
        wait_for(lambda pid=pid: not os.path.exists(f"/proc/{pid}"), timeout=10, what=f"worker {pid} to exit")
    assert not _listening(port)


def test_sim_headset_with_a_wrong_token_says_so_and_exits_1(dexlab_env, tmp_path: Path) -> None:  # noqa: ANN001
    port = free_port()
    env = {**dexlab_env, "DEXLAB_GATEWAY_PORT": str(port)}
    gateway = dexlab_process(["gateway", "--workers", "1"], env, tmp_path / "gateway.log")
    wait_for(lambda: _listening(port) or gateway.poll() is not None, timeout=60, what="gateway to listen")
    headset = dexlab_process(["sim-headset", "--task", "bottle", "--dataset", "nope", "--episodes", "1",
                              "--token", "dxl_wrong", "--url", f"ws://127.0.0.1:{port}"], env, tmp_path / "hs.log")
    assert headset.wait(timeout=60) == 1
    errors = [line for line in (tmp_path / "hs.log").read_text().splitlines() if line.startswith("error:")]
    assert errors == ["error: gateway closed the connection: 1008 unknown token (a write-scope token is required) "
                      "(the gateway log says more)"]
    assert stop_process(gateway) == 0, (tmp_path / "gateway.log").read_text()


def test_sim_headset_and_gateway_print_only_our_lines(dexlab_env, make_token, tmp_path: Path) -> None:  # noqa: ANN001
    """Every episode opens a simulation in the gateway: no pybullet `argv[0]=` or build-time banner anywhere."""
    from tests.foundation.test_up import assert_only_our_output

    port = free_port()
    env = {**dexlab_env, "DEXLAB_GATEWAY_PORT": str(port)}
    gateway = dexlab_process(["gateway", "--workers", "1"], env, tmp_path / "gateway.log")
    wait_for(lambda: _listening(port) or gateway.poll() is not None, timeout=60, what="gateway to listen")
    headset = dexlab_process(["sim-headset", "--task", "ball", "--dataset", "quiet", "--episodes", "2", "--fast",
                              "--token", make_token("write"), "--url", f"ws://127.0.0.1:{port}"], env,
                             tmp_path / "hs.log")
    assert headset.wait(timeout=120) == 0, (tmp_path / "hs.log").read_text()
    assert stop_process(gateway) == 0
    headset_out, gateway_out = (tmp_path / "hs.log").read_text(), (tmp_path / "gateway.log").read_text()
    assert_only_our_output(headset_out)
    assert_only_our_output(gateway_out)
    assert "ball -> quiet" in headset_out and "gateway listening on" in gateway_out
