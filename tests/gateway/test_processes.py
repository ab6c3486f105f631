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
