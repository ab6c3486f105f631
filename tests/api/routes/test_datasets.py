"""Datasets: list, detail with label counts, export."""

from __future__ import annotations

import pytest


def test_list_and_detail_count_episodes_by_label(client, auth, factory):
    factory("episode", dataset="bottle-demos", label="success", steps=4)
    factory("episode", dataset="bottle-demos", label="discard", steps=6)
    factory("episode", dataset="ball-demos", task="ball")
    body = client.get("/api/v1/datasets", headers=auth["read"]).json()
    assert body["count"] == 2
    bottle = next(d for d in body["data"] if d["name"] == "bottle-demos")
    assert (bottle["episodes"], bottle["steps"], bottle["labels"]) == (2, 10, {"success": 1, "discard": 1})
    detail = client.get(f"/api/v1/datasets/{bottle['id']}", headers=auth["read"]).json()
    assert detail["labels"] == bottle["labels"]
    assert client.get("/api/v1/datasets?limit=1", headers=auth["read"]).json()["count"] == 2


def test_datasets_need_a_token_and_exist(client, auth):
    assert client.get("/api/v1/datasets").status_code == 401
    response = client.get("/api/v1/datasets/5", headers=auth["read"])
    assert response.status_code == 404 and response.json()["error"]["message"] == "Dataset not found."


def test_export_format_is_checked(client, auth, factory):
    factory("episode", dataset="d")
    assert client.get("/api/v1/datasets/1/export?format=csv", headers=auth["read"]).status_code == 422
    assert client.get("/api/v1/datasets/1/export").status_code == 401


@pytest.mark.parametrize(("fmt", "media"), [("lerobot", "application/zip"), ("robomimic", "application/x-hdf5")])
def test_export_downloads_a_file(client, auth, factory, fmt, media):
    factory("episode", dataset="d", label="success")
    response = client.get(f"/api/v1/datasets/1/export?format={fmt}", headers=auth["read"])
    assert response.status_code == 200, response.text
    assert response.headers["content-type"].startswith(media) and len(response.content) > 0


def test_export_of_a_dataset_without_exportable_episodes_is_409(client, auth, factory):
    factory("episode", dataset="d", status="aborted")
    response = client.get("/api/v1/datasets/1/export", headers=auth["read"])
    assert response.status_code == 409 and response.json()["error"]["code"] == "export_failed"
