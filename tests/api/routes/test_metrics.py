"""Metric histories: keys, downsampling that keeps extremes, CSV export."""

from __future__ import annotations


def test_keys_summarise_each_metric(client, auth, factory):
    run_id = factory("run")
    factory("metrics", run_id=run_id, n=50, key="losses/qf1")
    factory("metrics", run_id=run_id, n=20, key="charts/success_rate")
    body = client.get(f"/api/v1/runs/{run_id}/metrics/keys", headers=auth["read"]).json()
    assert body["count"] == 2
    assert [(k["key"], k["count"], k["last_step"]) for k in body["data"]] == [("charts/success_rate", 20, 19),
                                                                            ("losses/qf1", 50, 49)]


def test_small_series_come_back_raw(client, auth, factory):
    run_id = factory("run")
    factory("metrics", run_id=run_id, n=30)
    body = client.get(f"/api/v1/runs/{run_id}/metrics?keys=charts/episodic_return", headers=auth["read"]).json()
    series = body["data"][0]
    assert (series["downsampled"], series["total"], len(series["step"])) == (False, 30, 30)


def test_downsampling_bounds_the_size_and_keeps_extremes(client, auth, factory, db_session):
    from backend.db.models import Metric

    run_id = factory("run")
    factory("metrics", run_id=run_id, n=5000)
    db_session.add(Metric(run_id=run_id, key="charts/episodic_return", step=5000, wall_time=1.0, value=1e6))
    db_session.add(Metric(run_id=run_id, key="charts/episodic_return", step=5001, wall_time=1.0, value=-1e6))
    db_session.commit()
    series = client.get(f"/api/v1/runs/{run_id}/metrics?max_points=100", headers=auth["read"]).json()["data"][0]
    assert series["downsampled"] and series["total"] == 5002 and len(series["step"]) <= 100
    assert max(series["max"]) == 1e6 and min(series["min"]) == -1e6
    assert series["step"] == sorted(series["step"])


def test_metrics_input_is_checked(client, auth, factory):
    run_id = factory("run")
    assert client.get(f"/api/v1/runs/{run_id}/metrics?max_points=1", headers=auth["read"]).status_code == 422
    assert client.get("/api/v1/runs/77/metrics", headers=auth["read"]).status_code == 404
    assert client.get(f"/api/v1/runs/{run_id}/metrics").status_code == 401


def test_csv_export_has_every_raw_point(client, auth, factory):
    run_id = factory("run")
    factory("metrics", run_id=run_id, n=25, key="a")
    factory("metrics", run_id=run_id, n=5, key="b")
    response = client.get(f"/api/v1/runs/{run_id}/metrics.csv?keys=a", headers=auth["read"])
    lines = response.text.strip().splitlines()
    assert response.headers["content-type"].startswith("text/csv")
    assert lines[0] == "key,step,wall_time,value" and len(lines) == 26 and lines[1].startswith("a,0,")
