"""`dexlab train`, `dexlab demos expert` and `dexlab eval check` as a user (or CI) runs them."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import httpx
from sqlalchemy import select

from backend.db.engine import session_scope
from backend.db.models import Evaluation, Policy, Run, RunStatus
from tests.utils.processes import REPO_ROOT, dexlab_process, start_worker, stop_process, wait_for

TINY_BC = {"hidden_sizes": [32, 32], "batch_size": 32, "eval_episodes": 2, "eval_every": 0, "torch_threads": 1}


def dexlab(args: list[str], env: dict[str, str], timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "backend.cli", *args], cwd=REPO_ROOT, text=True,
                          capture_output=True, env={**os.environ, **env}, timeout=timeout)


def test_train_rejects_a_bad_job_spec_with_the_valid_names(dexlab_env: dict[str, str]) -> None:
    out = dexlab(["train", "--algo", "dqn", "--task", "bottle"], dexlab_env)
    assert out.returncode == 2 and "Available: bc, sac, bc-sac, cl-sac, awac, ppo" in out.stderr
    out = dexlab(["train", "--algo", "bc", "--task", "cup"], dexlab_env)
    assert out.returncode == 2 and "bottle, ball, drill" in out.stderr
    out = dexlab(["train", "--algo", "cl-sac", "--task", "bottle", "--dataset", "missing"], dexlab_env)
    assert out.returncode == 2 and "Unknown dataset 'missing'" in out.stderr
    with session_scope() as session:
        assert session.query(Run).count() == 0, "a refused job spec must write nothing"


def test_demos_then_train_waits_and_prints_the_run_id_last(dexlab_env: dict[str, str], tmp_path: Path) -> None:
    out = dexlab(["demos", "expert", "--task", "bottle", "--dataset", "d", "--episodes", "2"], dexlab_env)
    assert out.returncode == 0 and "recorded 2 episodes into 'd'" in out.stdout
    worker = start_worker(dexlab_env, tmp_path, "w1")
    try:
        out = dexlab(["train", "--algo", "bc", "--task", "bottle", "--dataset", "d", "--budget-steps", "50",
                      "--set", json.dumps(TINY_BC)], dexlab_env)
    finally:
        stop_process(worker)
    assert out.returncode == 0, out.stderr
    *_, exported, last = out.stdout.strip().splitlines()
    run_id = int(last)
    with session_scope() as session:
        run = session.get(Run, run_id)
        assert run.status == RunStatus.succeeded and run.algorithm == "bc" and run.total_steps == 50
        policy = session.scalar(select(Policy).where(Policy.run_id == run_id))
    assert exported == f"exported policy {policy.id}: dexlab eval run --policy {policy.id}"


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def test_eval_check_fails_below_the_bar_over_rest(dexlab_env: dict[str, str], tmp_path: Path,
                                                 make_token) -> None:  # noqa: ANN001
    with session_scope() as session:
        run = Run(algorithm="cl-sac", task="bottle", config={}, status=RunStatus.succeeded.value)
        session.add(run)
        session.flush()
        session.add(Evaluation(run_id=run.id, kind="final", n_episodes=50, success_rate=0.86, success_ci_low=0.74,
                               success_ci_high=0.93, mean_reward=900.0))
        run_id = run.id
    port = _free_port()
    env = {**dexlab_env, "DEXLAB_API_URL": f"http://127.0.0.1:{port}", "DEXLAB_TOKEN": make_token("read")}
    api = dexlab_process(["up", "--no-worker"], {**env, "DEXLAB_API_PORT": str(port),
                                                 "DEXLAB_GATEWAY_PORT": str(_free_port()),
                                                 "DEXLAB_ROBOT_PORT": str(_free_port())}, tmp_path / "up.log")
    try:
        wait_for(lambda: _up(port), timeout=60, what="API to answer")
        failing = dexlab(["eval", "check", "--run", str(run_id), "--min-success", "0.9"], env)
        passing = dexlab(["eval", "check", "--run", str(run_id), "--min-success", "0.8"], env)
        unauthorised = dexlab(["eval", "check", "--run", str(run_id)], {**env, "DEXLAB_TOKEN": "dxl_wrong"})
    finally:
        stop_process(api)
    assert failing.returncode == 1 and "FAIL" in failing.stdout and "0.860" in failing.stdout
    assert passing.returncode == 0 and "PASS" in passing.stdout
    assert unauthorised.returncode == 2 and "401" in unauthorised.stderr


def _up(port: int) -> bool:
    try:
        return httpx.get(f"http://127.0.0.1:{port}/api/v1/health", timeout=2).status_code == 200
    except httpx.HTTPError:
        return False
