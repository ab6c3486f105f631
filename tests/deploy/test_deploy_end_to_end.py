"""Deployment end to end: expert demos -> a BC policy trained by a real Celery job -> a real `dexlab robot`
process, registered, deployed to, evaluated and rolled back over REST."""

from __future__ import annotations

import hashlib
import io
import zipfile
from pathlib import Path

from fastapi.testclient import TestClient

from tests.api.robot_endpoints import robot_process
from tests.deploy.training import train_tiny_bc_policy
from tests.utils.processes import wait_for

N_EPISODES = 5


def _deployment(client: TestClient, headers: dict[str, str], deployment_id: int) -> dict:
    response = client.get(f"/api/v1/deployments/{deployment_id}", headers=headers)
    assert response.status_code == 200
    return response.json()


def _wait(client, headers, deployment_id, what, predicate) -> dict:
    wait_for(lambda: predicate(_deployment(client, headers, deployment_id)), timeout=30,
             what=f"deployment {deployment_id} {what}")
    return _deployment(client, headers, deployment_id)


def test_trained_policy_deploys_to_a_robot_process_evaluates_and_rolls_back(
        client: TestClient, auth: dict[str, dict[str, str]], make_token, dexlab_env: dict[str, str],
        tmp_path: Path) -> None:
    read, admin = auth["read"], auth["admin"]
    policy = train_tiny_bc_policy(client, auth["write"], dexlab_env, tmp_path)
    download = client.get(f"/api/v1/policies/{policy['id']}/download", headers=read)
    assert download.status_code == 200
    with zipfile.ZipFile(io.BytesIO(download.content)) as archive:
        assert hashlib.sha256(archive.read("policy.safetensors")).hexdigest() == policy["sha256"]
    with robot_process(dexlab_env, tmp_path) as robot:
        registered = client.post("/api/v1/robots", headers=admin, json={
            "name": "sim-arm", "url": robot.url, "token": make_token("write"), "task": "bottle"})
        assert registered.status_code == 201, registered.text
        robot_id = registered.json()["id"]
        health = client.get(f"/api/v1/robots/{robot_id}/health", headers=read).json()
        assert health["ok"] is True and health["detail"]["policy_sha256"] is None

        # first: the trained policy, evaluated on request once active
        pushed = client.post(f"/api/v1/robots/{robot_id}/deployments", headers=admin,
                             json={"policy_id": policy["id"], "eval_episodes": 0})
        assert pushed.status_code == 202 and pushed.json()["status"] == "pending"
        first = _wait(client, read, pushed.json()["id"], "active", lambda d: d["status"] != "pending")
        assert first["status"] == "active", first["error"]
        detail = client.get(f"/api/v1/robots/{robot_id}/health", headers=read).json()["detail"]
        assert detail["policy_sha256"] == policy["sha256"] and detail["task"] == "bottle"
        asked = client.post(f"/api/v1/deployments/{first['id']}/episodes", headers=auth["write"],
                            json={"n": N_EPISODES, "seed": 100})
        assert asked.status_code == 202
        first = _wait(client, read, first["id"], f"{N_EPISODES} episodes", lambda d: d["episodes"] == N_EPISODES)
        assert 0 <= first["successes"] <= N_EPISODES and first["error"] is None
        assert first["success_rate"] == first["successes"] / N_EPISODES
        shown = client.get(f"/api/v1/robots/{robot_id}", headers=read).json()
        assert shown["status"] == "online" and shown["current"]["id"] == first["id"]
        assert shown["current"]["episodes"] == N_EPISODES and shown["current"]["successes"] == first["successes"]

        # second: the same policy again with evaluation at deploy time supersedes the first
        second = client.post(f"/api/v1/robots/{robot_id}/deployments", headers=admin,
                             json={"policy_id": policy["id"], "eval_episodes": 2, "seed": 100}).json()
        second = _wait(client, read, second["id"], "evaluated", lambda d: d["episodes"] == 2 or d["status"] == "failed")
        assert second["status"] == "active" and second["previous_id"] == first["id"]
        assert _deployment(client, read, first["id"])["status"] == "superseded"

        # roll back: the second is rolled_back, the first's policy is pushed again as a new deployment
        back = client.post(f"/api/v1/robots/{robot_id}/rollback", headers=admin)
        assert back.status_code == 202 and back.json()["policy_id"] == policy["id"]
        again = _wait(client, read, back.json()["id"], "active", lambda d: d["status"] != "pending")
        assert again["status"] == "active", again["error"]
        assert _deployment(client, read, second["id"])["status"] == "rolled_back"
        history = client.get(f"/api/v1/robots/{robot_id}/deployments", headers=read).json()
        assert [d["status"] for d in history["data"]] == ["active", "rolled_back", "superseded"]
        assert client.get(f"/api/v1/robots/{robot_id}", headers=read).json()["current"]["id"] == again["id"]
