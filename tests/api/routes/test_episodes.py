"""Episodes: list and filter, detail, step data, label and discard."""

from __future__ import annotations


def test_list_filters_by_task_label_and_status(client, auth, factory):
    factory("episode", task="bottle", label="success")
    factory("episode", task="ball", label="failure")
    factory("episode", task="ball", label="success", status="aborted")
    read = auth["read"]
    assert client.get("/api/v1/episodes", headers=read).json()["count"] == 3
    assert client.get("/api/v1/episodes?task=ball", headers=read).json()["count"] == 2
    assert client.get("/api/v1/episodes?label=success&status=complete", headers=read).json()["count"] == 1
    assert client.get("/api/v1/episodes?label=great", headers=read).status_code == 422


def test_detail_lists_arrays_and_steps_slices_them(client, auth, factory):
    episode_id = factory("episode", steps=10)
    detail = client.get(f"/api/v1/episodes/{episode_id}", headers=auth["read"]).json()
    assert "observation.state" in detail["array_names"] and detail["num_steps"] == 10
    steps = client.get(f"/api/v1/episodes/{episode_id}/steps?names=action,next.reward&start=2&stop=5",
                       headers=auth["read"]).json()
    assert set(steps["arrays"]) == {"action", "next.reward"}
    assert steps["arrays"]["next.reward"]["data"] == [2.0, 3.0, 4.0]
    assert steps["arrays"]["action"]["shape"] == [3, 8]
    response = client.get(f"/api/v1/episodes/{episode_id}/steps?names=nope", headers=auth["read"])
    assert response.status_code == 404 and response.json()["error"]["message"] == "Episode has no array 'nope'."


def test_label_and_discard_need_write_scope(client, auth, factory):
    episode_id = factory("episode")
    url = f"/api/v1/episodes/{episode_id}"
    assert client.patch(url, json={"label": "discard"}).status_code == 401
    assert client.patch(url, json={"label": "discard"}, headers=auth["read"]).status_code == 403
    response = client.patch(url, json={"label": "discard", "notes": "hand lost"}, headers=auth["write"])
    assert response.status_code == 200 and (response.json()["label"], response.json()["notes"]) == ("discard",
                                                                                                    "hand lost")


def test_bad_label_is_422_and_changes_nothing(client, auth, factory):
    episode_id = factory("episode", label="success")
    for body in ({"label": "maybe"}, {"notes": 3}, {"status": "complete"}):
        response = client.patch(f"/api/v1/episodes/{episode_id}", json={**body}, headers=auth["write"])
        assert response.status_code == 422
        assert response.json()["error"]["fields"], body
    assert client.get(f"/api/v1/episodes/{episode_id}", headers=auth["read"]).json()["label"] == "success"
