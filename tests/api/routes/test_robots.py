"""Robots and deployments: register, health, deploy (background push), status, roll back."""

from __future__ import annotations

from backend.db.models import Deployment, RobotEndpoint
from tests.api.fake_robot import fake_robot
from tests.api.helpers import count_rows
from tests.utils.processes import wait_for


def _wait_status(client, auth, deployment_id, status):
    wait_for(lambda: client.get(f"/api/v1/deployments/{deployment_id}", headers=auth["read"]).json()["status"]
             == status, timeout=15, what=f"deployment {deployment_id} {status}")
    return client.get(f"/api/v1/deployments/{deployment_id}", headers=auth["read"]).json()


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


def test_deploy_goes_active_counts_episodes_and_rolls_back(client, auth, factory):
    first, second = factory("policy", weights=b"first"), factory("policy", weights=b"second")
    with fake_robot() as robot:
        robot_id = factory("robot", url=robot.url, token=robot.token)
        assert client.get(f"/api/v1/robots/{robot_id}/health", headers=auth["read"]).json()["ok"] is True
        response = client.post(f"/api/v1/robots/{robot_id}/deployments", json={"policy_id": first, "eval_episodes": 4},
                               headers=auth["admin"])
        assert response.status_code == 202 and response.json()["status"] == "pending"
        one = _wait_status(client, auth, response.json()["id"], "active")
        wait_for(lambda: client.get(f"/api/v1/deployments/{one['id']}", headers=auth["read"]).json()["episodes"] == 4,
                 timeout=15, what="evaluation episodes")
        assert client.get(f"/api/v1/deployments/{one['id']}", headers=auth["read"]).json()["success_rate"] == 0.5
        two = client.post(f"/api/v1/robots/{robot_id}/deployments", json={"policy_id": second, "eval_episodes": 0},
                          headers=auth["admin"]).json()
        _wait_status(client, auth, two["id"], "active")
        assert two["previous_id"] == one["id"]
        assert client.get(f"/api/v1/robots/{robot_id}", headers=auth["read"]).json()["current"]["id"] == two["id"]
        back = client.post(f"/api/v1/robots/{robot_id}/rollback", headers=auth["admin"])
        assert back.status_code == 202 and back.json()["policy_id"] == first
        _wait_status(client, auth, back.json()["id"], "active")
        assert client.get(f"/api/v1/deployments/{two['id']}", headers=auth["read"]).json()["status"] == "rolled_back"
        assert len(robot.loaded) == 3
        history = client.get(f"/api/v1/robots/{robot_id}/deployments", headers=auth["read"]).json()
        assert history["count"] == 3
        again = client.post(f"/api/v1/robots/{robot_id}/rollback", headers=auth["admin"])
        assert again.status_code == 409 and again.json()["error"]["message"] == "Nothing to roll back to."


def test_deploy_with_wrong_robot_token_fails(client, auth, factory):
    policy_id = factory("policy")
    with fake_robot() as robot:
        robot_id = factory("robot", url=robot.url, token="wrong")
        response = client.post(f"/api/v1/robots/{robot_id}/deployments", json={"policy_id": policy_id},
                               headers=auth["admin"])
        failed = _wait_status(client, auth, response.json()["id"], "failed")
    assert "refused the token" in failed["error"]


def test_deploy_input_and_scope(client, auth, factory):
    robot_id = factory("robot")
    url = f"/api/v1/robots/{robot_id}/deployments"
    assert client.post(url, json={"policy_id": 1}).status_code == 401
    assert client.post(url, json={"policy_id": 1}, headers=auth["write"]).status_code == 403
    response = client.post(url, json={"policy_id": 42}, headers=auth["admin"])
    assert response.status_code == 422 and response.json()["error"]["fields"][0]["loc"] == ["body", "policy_id"]
    assert client.post(url, json={"policy_id": 1, "eval_episodes": -1}, headers=auth["admin"]).status_code == 422
    assert count_rows(Deployment) == 0
    assert client.get("/api/v1/deployments/9", headers=auth["read"]).status_code == 404
