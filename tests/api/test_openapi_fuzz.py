"""Schemathesis against the OpenAPI spec: no input makes the server answer 5xx."""

from __future__ import annotations

import pytest


@pytest.mark.timeout(120)
def test_no_route_answers_a_server_error(client, make_token, factory):
    import schemathesis
    from hypothesis import HealthCheck, given, settings
    from schemathesis.checks import not_a_server_error

    run_id = factory("run", status="succeeded")
    factory("metrics", run_id=run_id, n=20)
    factory("episode")
    token = make_token("admin")
    schema = schemathesis.openapi.from_asgi("/api/v1/openapi.json", client.app)
    failures = []
    for operation in schema.get_all_operations():
        op = operation.ok()
        if op.path.endswith(("/stream", "/health", "/deployments", "/rollback", "/export")):
            continue

        @settings(max_examples=8, deadline=None, database=None,
                  suppress_health_check=list(HealthCheck))
        @given(case=op.as_strategy())
        def check(case) -> None:  # noqa: ANN001
            response = case.call(headers={"Authorization": f"Bearer {token}"})
            case.validate_response(response, checks=[not_a_server_error])

        try:
            check()
        except Exception as exc:  # noqa: BLE001 - collect every operation's failure
            failures.append(f"{op.method.upper()} {op.path}: {exc}")
    assert not failures, "\n".join(failures)
