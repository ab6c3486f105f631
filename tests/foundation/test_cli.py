"""The `dexlab` command: config, token creation, and one clear line for every bad configuration."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
from pathlib import Path

from tests.utils.processes import REPO_ROOT


def dexlab(args: list[str], env: dict[str, str], timeout: float = 60) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "backend.cli", *args], cwd=REPO_ROOT, text=True,
                          capture_output=True, env={**os.environ, **env}, timeout=timeout)


def test_config_masks_secrets(dexlab_env: dict[str, str]) -> None:
    out = dexlab(["config"], {**dexlab_env, "DEXLAB_SECRET_KEY": "s3cr3t-value"})
    assert out.returncode == 0
    assert "DEXLAB_SECRET_KEY" in out.stdout and "s3cr3t-value" not in out.stdout


def test_token_create_prints_token_alone_on_last_line(dexlab_env: dict[str, str]) -> None:
    out = dexlab(["token", "create", "--scope", "write"], dexlab_env)
    assert out.returncode == 0, out.stderr
    last = out.stdout.strip().splitlines()[-1]
    assert last.startswith("dxl_") and " " not in last


def test_token_create_rejects_unknown_scope(dexlab_env: dict[str, str]) -> None:
    out = dexlab(["token", "create", "--scope", "root"], dexlab_env)
    assert out.returncode != 0 and "read, write, admin" in out.stderr


def _assert_one_clear_line(out: subprocess.CompletedProcess[str], setting: str) -> None:
    assert out.returncode != 0
    assert "Traceback" not in out.stderr + out.stdout
    lines = [line for line in out.stderr.strip().splitlines() if line.strip()]
    assert len(lines) == 1 and setting in lines[0], out.stderr


def test_unparsable_database_url_is_one_clear_line(dexlab_env: dict[str, str]) -> None:
    out = dexlab(["db", "upgrade"], {**dexlab_env, "DEXLAB_DATABASE_URL": "not a url"})
    _assert_one_clear_line(out, "DEXLAB_DATABASE_URL")


def test_unreachable_database_is_one_clear_line(dexlab_env: dict[str, str]) -> None:
    out = dexlab(["db", "upgrade"], {**dexlab_env,
                                     "DEXLAB_DATABASE_URL": "postgresql+psycopg://nobody@127.0.0.1:1/none"})
    _assert_one_clear_line(out, "DEXLAB_DATABASE_URL")


def test_unreachable_broker_is_one_clear_line(dexlab_env: dict[str, str]) -> None:
    out = dexlab(["worker"], {**dexlab_env, "DEXLAB_BROKER_URL": "redis://127.0.0.1:1/0"})
    _assert_one_clear_line(out, "DEXLAB_BROKER_URL")


def test_port_in_use_is_one_clear_line(dexlab_env: dict[str, str], tmp_path: Path) -> None:
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        out = dexlab(["up"], {**dexlab_env, "DEXLAB_API_PORT": str(port)})
    _assert_one_clear_line(out, "DEXLAB_API_PORT")


def test_invalid_setting_value_is_one_clear_line(dexlab_env: dict[str, str]) -> None:
    out = dexlab(["config"], {**dexlab_env, "DEXLAB_API_PORT": "eighty"})
    _assert_one_clear_line(out, "DEXLAB_API_PORT")
