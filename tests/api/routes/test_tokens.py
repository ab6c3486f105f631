"""`/api/v1/tokens`: admins create (with a lifetime), list (never the secret) and revoke tokens."""

from __future__ import annotations

from datetime import datetime, timedelta


def test_admin_creates_lists_and_revokes_a_token(client, auth) -> None:  # noqa: ANN001
    created = client.post("/api/v1/tokens", json={"scope": "write", "name": "hl2", "expires_in": "12h"},
                          headers=auth["admin"])
    assert created.status_code == 201, created.text
    body = created.json()
    raw = body["token"]
    assert raw.startswith(body["prefix"]) and body["scope"] == "write" and body["revoked_at"] is None
    lifetime = datetime.fromisoformat(body["expires_at"]) - datetime.fromisoformat(body["created_at"])
    assert abs(lifetime - timedelta(hours=12)) < timedelta(minutes=1)
    assert client.get("/api/v1/datasets", headers={"Authorization": f"Bearer {raw}"}).status_code == 200

    listed = client.get("/api/v1/tokens", headers=auth["admin"])
    assert listed.status_code == 200 and raw not in listed.text and "token" not in listed.json()["data"][0]
    assert body["id"] in [t["id"] for t in listed.json()["data"]] and listed.json()["count"] >= 4

    revoked = client.delete(f"/api/v1/tokens/{body['id']}", headers=auth["admin"])
    assert revoked.status_code == 200 and revoked.json()["revoked_at"] is not None
    refused = client.get("/api/v1/datasets", headers={"Authorization": f"Bearer {raw}"})
    assert refused.status_code == 401 and refused.json()["error"]["message"] == "Token revoked."
    assert client.delete("/api/v1/tokens/999999", headers=auth["admin"]).status_code == 404


def test_expired_token_is_refused_with_a_clear_error(client, auth, db_session) -> None:  # noqa: ANN001
    from backend.db.base import utcnow
    from backend.db.models import Scope
    from backend.security import create_token

    _, raw = create_token(db_session, scope=Scope.read, expires_at=utcnow() - timedelta(seconds=1))
    db_session.commit()
    refused = client.get("/api/v1/datasets", headers={"Authorization": f"Bearer {raw}"})
    assert refused.status_code == 401 and refused.json()["error"]["message"] == "Token expired."


def test_tokens_are_admin_only_and_lifetimes_are_validated(client, auth) -> None:  # noqa: ANN001
    for scope in ("read", "write"):
        assert client.get("/api/v1/tokens", headers=auth[scope]).status_code == 403
        assert client.post("/api/v1/tokens", json={}, headers=auth[scope]).status_code == 403
    assert client.get("/api/v1/tokens").status_code == 401
    for bad in ("30", "1w", "0d", "-1h"):
        answer = client.post("/api/v1/tokens", json={"expires_in": bad}, headers=auth["admin"])
        assert answer.status_code == 422, (bad, answer.text)
