"""Policies: list, detail, download of weights + config."""

from __future__ import annotations

import io
import json
import zipfile


def test_list_filter_detail_and_download(client, auth, factory):
    run_id = factory("run")
    policy_id = factory("policy", run_id=run_id, weights=b"w" * 100)
    factory("policy", task="ball", weights=b"other")
    body = client.get(f"/api/v1/policies?run_id={run_id}", headers=auth["read"]).json()
    assert body["count"] == 1 and body["data"][0]["id"] == policy_id and "config" not in body["data"][0]
    detail = client.get(f"/api/v1/policies/{policy_id}", headers=auth["read"]).json()
    assert detail["config"] == {"format": "dexlab-policy/1"} and "artifact_uri" not in detail
    response = client.get(f"/api/v1/policies/{policy_id}/download", headers=auth["read"])
    assert response.status_code == 200 and response.headers["x-weights-sha256"] == detail["sha256"]
    archive = zipfile.ZipFile(io.BytesIO(response.content))
    assert archive.read("policy.safetensors") == b"w" * 100
    assert json.loads(archive.read("config.json")) == detail["config"]


def test_missing_policy_and_auth(client, auth):
    assert client.get("/api/v1/policies").status_code == 401
    response = client.get("/api/v1/policies/3/download", headers=auth["read"])
    assert response.status_code == 404 and response.json()["error"]["message"] == "Policy not found."
