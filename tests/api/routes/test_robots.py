"""Robots and deployments against the real robot endpoint (worker/robot, in-process): register, health,
deploy (background push), evaluation episodes, superseded, roll back, refusals."""

from __future__ import annotations

import hashlib

import pytest

from backend.db.engine import session_scope
from backend.db.models import Deployment, Policy, RobotEndpoint
from backend.services.robot_client import RobotClient, RobotError
from tests.api.helpers import count_rows
from tests.api.robot_endpoints import exported_policy, sim_robot
from tests.utils.processes import wait_for


def _get(client, auth, deployment_id):
    return client.get(f"/api/v1/deployments/{deployment_id}", headers=auth["read"]).json()


def _wait_status(client, auth, deployment_id, status):
    wait_for(lambda: _get(client, auth, deployment_id)["status"] == status, timeout=20,
             what=f"deployment {deployment_id} {status}")
    return _get(client, auth, deployment_id)


def _wait_episodes(client, auth, deployment_id, n):
    wait_for(lambda: _get(client, auth, deployment_id)["episodes"] == n, timeout=30,
             what=f"deployment {deployment_id} to count {n} episodes")
    return _get(client, auth, deployment_id)


def _policy(factory, seed, **fields):
    weights, config = exported_policy(seed)
    return factory("policy", weights=weights, config=config, **fields), hashlib.sha256(weights).hexdigest()


@pytest.fixture
def robot():
    with sim_robot() as endpoint:
        yield endpoint


def test_register_never_returns_the_token(client, auth):
    body = {"name": "arm-1", "url": "ws://10.0.0.5:8766/v1/robot", "token": "s3cret", "task": "bottle"}
    assert client.post("/api/v1/robots", json=body, headers=auth["write"]).status_code == 403
    response = client.post("/api/v1/robots", json=body, headers=auth["admin"])
    assert response.status_code == 201 and response.json()["has_token"] is True
    assert "s3cret" not in response.text
    assert "s3cret" not in client.get("/api/v1/robots", headers=auth["read"]).text
    again = client.post("/api/v1/robots", json=body, headers=auth["admin"])
    assert again.status_code == 409
    assert again.json()["error"]["message"] == "A robot with this name is already registered."


def test_bad_robot_is_422_and_writes_nothing(client, auth):
    for body in ({"name": "x", "url": "http://host:1"}, {"name": "", "url": "ws://h:1"},
                 {"name": "x", "url": "ws://h:1", "task": "cup"}, {"url": "ws://h:1"}):
        assert client.post("/api/v1/robots", json=body, headers=auth["admin"]).status_code == 422, body
    assert count_rows(RobotEndpoint) == 0


def test_health_reports_unreachable_robot(client, auth, factory):
    robot_id = factory("robot", url="ws://127.0.0.1:9/v1/robot")
    body = client.get(f"/api/v1/robots/{robot_id}/health", headers=auth["read"]).json()
    assert body["ok"] is False and body["status"] == "unreachable" and "cannot reach" in body["error"]


def test_client_speaks_the_robot_protocol(robot, make_token):
    weights, config = exported_policy(1)
    sha = hashlib.sha256(weights).hexdigest()
    with RobotClient(robot.url, make_token("write")) as client:
        assert client.welcome["task"] == "bottle" and client.welcome["obs_dim"] == 20
        assert client.status()["policy_sha256"] is None
        with pytest.raises(RobotError) as refused:
            client.run_episodes(1)
        assert refused.value.code == "no_policy"
        with pytest.raises(RobotError) as mismatch:
            client.load_policy(weights, config, "0" * 64)
        assert mismatch.value.code == "sha256_mismatch"
        assert client.load_policy(weights, config)["sha256"] == sha
        seen = []
        summary = client.run_episodes(3, seed=7, on_episode=seen.append)
        assert [e["seed"] for e in seen] == [7, 8, 9] and summary["n"] == 3
        assert summary["successes"] == sum(e["success"] for e in seen) and summary["policy_sha256"] == sha
        assert client.status()["policy_sha256"] == sha
    with pytest.raises(RobotError, match="refused the token"), RobotClient(robot.url, make_token("read")):
        pass


def test_deploy_goes_active_counts_episodes_supersedes_and_rolls_back(client, auth, factory, robot, make_token):
    (first, first_sha), (second, second_sha) = _policy(factory, 1), _policy(factory, 2)
    robot_id = factory("robot", url=robot.url, token=make_token("write"), task="bottle")
    health = client.get(f"/api/v1/robots/{robot_id}/health", headers=auth["read"]).json()
    assert health["ok"] is True and health["detail"]["task"] == "bottle" and health["detail"]["policy_sha256"] is None
    response = client.post(f"/api/v1/robots/{robot_id}/deployments", json={"policy_id": first, "eval_episodes": 4},
                           headers=auth["admin"])
    assert response.status_code == 202 and response.json()["status"] == "pending"
    one = _wait_status(client, auth, response.json()["id"], "active")
    one = _wait_episodes(client, auth, one["id"], 4)
    assert one["success_rate"] == one["successes"] / 4 and one["error"] is None
    more = client.post(f"/api/v1/deployments/{one['id']}/episodes", json={"n": 2, "seed": 4}, headers=auth["write"])
    assert more.status_code == 202
    assert _wait_episodes(client, auth, one["id"], 6)["successes"] >= one["successes"]
    two = client.post(f"/api/v1/robots/{robot_id}/deployments", json={"policy_id": second, "eval_episodes": 0},
                      headers=auth["admin"]).json()
    _wait_status(client, auth, two["id"], "active")
    assert two["previous_id"] == one["id"]
    assert _get(client, auth, one["id"])["status"] == "superseded"
    assert client.get(f"/api/v1/robots/{robot_id}", headers=auth["read"]).json()["current"]["id"] == two["id"]
    detail = client.get(f"/api/v1/robots/{robot_id}/health", headers=auth["read"]).json()["detail"]
    assert detail["policy_sha256"] == second_sha
    back = client.post(f"/api/v1/robots/{robot_id}/rollback", headers=auth["admin"])
    assert back.status_code == 202 and back.json()["policy_id"] == first
    _wait_status(client, auth, back.json()["id"], "active")
    assert _get(client, auth, two["id"])["status"] == "rolled_back"
    detail = client.get(f"/api/v1/robots/{robot_id}/health", headers=auth["read"]).json()["detail"]
    assert detail["policy_sha256"] == first_sha
    history = client.get(f"/api/v1/robots/{robot_id}/deployments", headers=auth["read"]).json()
    assert history["count"] == 3
    assert [d["status"] for d in history["data"]] == ["active", "rolled_back", "superseded"]
    again = client.post(f"/api/v1/robots/{robot_id}/rollback", headers=auth["admin"])
    assert again.status_code == 409 and again.json()["error"]["message"] == "Nothing to roll back to."


def test_deploy_waits_while_the_robot_is_busy_evaluating(client, auth, factory, robot, make_token):
    (first, _), (second, second_sha) = _policy(factory, 1), _policy(factory, 2)
    robot_id = factory("robot", url=robot.url, token=make_token("write"))
    one = client.post(f"/api/v1/robots/{robot_id}/deployments", json={"policy_id": first, "eval_episodes": 8},
                      headers=auth["admin"]).json()
    wait_for(lambda: _get(client, auth, one["id"])["episodes"] >= 1, timeout=20, what="evaluation to start")
    two = client.post(f"/api/v1/robots/{robot_id}/deployments", json={"policy_id": second, "eval_episodes": 0},
                      headers=auth["admin"]).json()
    _wait_status(client, auth, two["id"], "active")
    one = _get(client, auth, one["id"])
    assert one["episodes"] == 8 and one["status"] == "superseded" and one["error"] is None
    detail = client.get(f"/api/v1/robots/{robot_id}/health", headers=auth["read"]).json()["detail"]
    assert detail["policy_sha256"] == second_sha


def test_deploy_with_wrong_robot_token_fails(client, auth, factory, robot):
    policy_id, _ = _policy(factory, 1)
    robot_id = factory("robot", url=robot.url, token="wrong")
    response = client.post(f"/api/v1/robots/{robot_id}/deployments", json={"policy_id": policy_id},
                           headers=auth["admin"])
    failed = _wait_status(client, auth, response.json()["id"], "failed")
    assert "refused the token" in failed["error"]


def test_robot_refuses_corrupted_or_unloadable_policies(client, auth, factory, robot, make_token):
    weights, config = exported_policy(1)
    corrupted = factory("policy", weights=weights, config=config)
    with session_scope() as session:
        session.get(Policy, corrupted).sha256 = "f" * 64
    unloadable = factory("policy", weights=b"not safetensors", config={"format": "dexlab-policy/1"})
    wrong_task, _ = _policy(factory, 3, task="drill")
    robot_id = factory("robot", url=robot.url, token=make_token("write"))
    errors = {}
    for policy_id in (corrupted, unloadable, wrong_task):
        response = client.post(f"/api/v1/robots/{robot_id}/deployments", json={"policy_id": policy_id},
                               headers=auth["admin"])
        errors[policy_id] = _wait_status(client, auth, response.json()["id"], "failed")["error"]
    assert "sha256_mismatch" in errors[corrupted]
    assert "invalid_value" in errors[unloadable]
    assert "task 'drill'" in errors[wrong_task]
    assert client.get(f"/api/v1/robots/{robot_id}", headers=auth["read"]).json()["current"] is None


def test_deploy_and_episodes_input_and_scope(client, auth, factory):
    robot_id = factory("robot")
    url = f"/api/v1/robots/{robot_id}/deployments"
    assert client.post(url, json={"policy_id": 1}).status_code == 401
    assert client.post(url, json={"policy_id": 1}, headers=auth["write"]).status_code == 403
    response = client.post(url, json={"policy_id": 42}, headers=auth["admin"])
    assert response.status_code == 422 and response.json()["error"]["fields"][0]["loc"] == ["body", "policy_id"]
    assert client.post(url, json={"policy_id": 1, "eval_episodes": -1}, headers=auth["admin"]).status_code == 422
    assert count_rows(Deployment) == 0
    assert client.get("/api/v1/deployments/9", headers=auth["read"]).status_code == 404
    assert client.post("/api/v1/deployments/9/episodes", json={"n": 1}, headers=auth["write"]).status_code == 404
    policy_id = factory("policy")
    with session_scope() as session:
        session.add(Deployment(robot_id=robot_id, policy_id=policy_id, status="failed"))
        session.flush()
        failed_id = session.query(Deployment.id).scalar()
    episodes = f"/api/v1/deployments/{failed_id}/episodes"
    assert client.post(episodes, json={"n": 1}, headers=auth["read"]).status_code == 403
    assert client.post(episodes, json={"n": 0}, headers=auth["write"]).status_code == 422
    refused = client.post(episodes, json={"n": 1}, headers=auth["write"])
    assert refused.status_code == 409
    assert refused.json()["error"]["message"] == "Only the active deployment can run episodes."
