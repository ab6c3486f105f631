"""Runs: create from a job spec, list/filter/sort/page, detail, cancel, retry, stream."""

from __future__ import annotations

from backend.db.models import Run
from tests.api.helpers import count_rows

SPEC = {"algorithm": "sac", "task": "bottle", "seed": 3, "preset": "fast", "budget_steps": 2000}


def test_create_run_queues_one_run_with_the_resolved_config(client, auth):
    response = client.post("/api/v1/runs", json=SPEC, headers=auth["write"])
    assert response.status_code == 201, response.text
    body = response.json()
    assert body["count"] == 1
    run = body["data"][0]
    assert (run["status"], run["algorithm"], run["seed"], run["total_steps"]) == ("queued", "sac", 3, 2000)
    detail = client.get(f"/api/v1/runs/{run['id']}", headers=auth["read"]).json()
    assert detail["config"]["total_env_steps"] == 2000 and detail["config"]["gamma"] == 0.98


def test_create_with_seeds_starts_one_run_per_seed(client, auth):
    response = client.post("/api/v1/runs", json={**SPEC, "seeds": [0, 1, 2], "name": "grp"}, headers=auth["write"])
    assert response.status_code == 201
    assert [r["seed"] for r in response.json()["data"]] == [0, 1, 2]
    assert [r["name"] for r in response.json()["data"]] == ["grp-s0", "grp-s1", "grp-s2"]


def test_create_run_without_token_is_401(client):
    response = client.post("/api/v1/runs", json=SPEC)
    assert response.status_code == 401
    assert response.json()["error"]["code"] == "unauthorized"


def test_create_run_with_read_token_is_403(client, auth):
    response = client.post("/api/v1/runs", json=SPEC, headers=auth["read"])
    assert response.status_code == 403
    assert response.json()["error"]["message"] == "This action needs a token with scope 'write'."


def test_invalid_specs_are_422_naming_the_field_and_write_nothing(client, auth, factory):
    cases = [({"algorithm": "dqn"}, "algorithm"), ({"task": "cup"}, "task"), ({"preset": "huge"}, "preset"),
             ({"overrides": {"gamma": 2.0}}, "overrides"), ({"overrides": {"nope": 1}}, "overrides"),
             ({"dataset": "missing"}, "dataset"), ({"seeds": [1, 1]}, "seeds"), ({"budget_steps": 0}, "budget_steps"),
             ({"overrides": {"total_env_steps": 5000}}, "overrides"),  # contradicts budget_steps 2000
             ({"extra": 1}, "extra")]
    for change, field in cases:
        response = client.post("/api/v1/runs", json={**SPEC, **change}, headers=auth["write"])
        assert response.status_code == 422, change
        error = response.json()["error"]
        assert error["code"] == "invalid_input"
        assert any(field in loc["loc"] or field in str(loc["loc"]) for loc in error["fields"]), (change, error)
    assert count_rows(Run) == 0


def test_unknown_algorithm_message_lists_the_valid_ones(client, auth):
    response = client.post("/api/v1/runs", json={**SPEC, "algorithm": "dqn"}, headers=auth["write"])
    assert response.json()["error"]["message"].startswith("Unknown algorithm 'dqn'. Available: bc, sac")


def test_probe_run_takes_budget_as_steps(client, auth):
    spec = {"kind": "probe", "algorithm": "probe", "task": "ball", "budget_steps": 7,
            "overrides": {"step_seconds": 0.01}}
    run = client.post("/api/v1/runs", json=spec, headers=auth["write"]).json()["data"][0]
    detail = client.get(f"/api/v1/runs/{run['id']}", headers=auth["read"]).json()
    assert detail["config"] == {"steps": 7, "step_seconds": 0.01} and detail["kind"] == "probe"


def test_list_filters_sorts_and_pages(client, auth, factory):
    ids = [factory("run", algorithm=a, task=t, seed=s, name=f"{a}-{t}-{s}")
           for a, t, s in [("sac", "bottle", 0), ("cl-sac", "bottle", 1), ("cl-sac", "ball", 2)]]
    factory("evaluation", run_id=ids[0], success_rate=0.2)
    factory("evaluation", run_id=ids[1], success_rate=0.9)
    body = client.get("/api/v1/runs?algorithm=cl-sac", headers=auth["read"]).json()
    assert body["count"] == 2 and {r["algorithm"] for r in body["data"]} == {"cl-sac"}
    body = client.get("/api/v1/runs?sort=-best_success&limit=2", headers=auth["read"]).json()
    assert body["count"] == 3 and [r["best_success"] for r in body["data"]] == [0.9, 0.2]
    body = client.get("/api/v1/runs?sort=seed&limit=1&offset=2", headers=auth["read"]).json()
    assert [r["seed"] for r in body["data"]] == [2]
    body = client.get("/api/v1/runs?task=ball&q=cl-sac", headers=auth["read"]).json()
    assert [r["id"] for r in body["data"]] == [ids[2]]
    assert client.get("/api/v1/runs?sort=bogus", headers=auth["read"]).status_code == 422
    assert client.get("/api/v1/runs?limit=0", headers=auth["read"]).status_code == 422


def test_missing_run_is_404(client, auth):
    response = client.get("/api/v1/runs/999", headers=auth["read"])
    assert response.status_code == 404
    assert response.json()["error"] == {"code": "not_found", "message": "Run not found.", "fields": []}


def test_cancel_queued_run_cancels_it(client, auth, factory):
    run_id = factory("run", status="queued")
    assert client.post(f"/api/v1/runs/{run_id}/cancel", headers=auth["read"]).status_code == 403
    response = client.post(f"/api/v1/runs/{run_id}/cancel", headers=auth["write"])
    assert response.status_code == 200 and response.json()["status"] == "cancelled"


def test_retry_copies_the_spec_of_a_failed_run_only(client, auth, factory):
    failed = factory("run", status="failed", seed=5, name="x")
    response = client.post(f"/api/v1/runs/{failed}/retry", headers=auth["write"])
    assert response.status_code == 201
    assert (response.json()["status"], response.json()["seed"], response.json()["name"]) == ("queued", 5, "x-retry")
    done = factory("run", status="succeeded")
    response = client.post(f"/api/v1/runs/{done}/retry", headers=auth["write"])
    assert response.status_code == 409
    assert response.json()["error"]["message"] == "Only failed or cancelled runs can be retried."


def test_stream_sends_state_then_end_for_a_finished_run(client, make_token, factory):
    run_id = factory("run", status="succeeded")
    factory("metrics", run_id=run_id, n=10)
    response = client.get(f"/api/v1/runs/{run_id}/stream?token={make_token('read')}")
    assert response.status_code == 200 and response.headers["content-type"].startswith("text/event-stream")
    assert "event: run" in response.text and '"points": 10' in response.text and "event: end" in response.text
    assert client.get(f"/api/v1/runs/{run_id}/stream").status_code == 401
