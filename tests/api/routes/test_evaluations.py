"""Evaluations: the CI JSON of a run, all evaluations, and the task x algorithm table."""

from __future__ import annotations


def test_run_evaluation_is_the_latest_final_one(client, auth, factory):
    run_id = factory("run", algorithm="cl-sac", seed=1)
    policy_id = factory("policy")
    factory("evaluation", run_id=run_id, kind="periodic", step=100, success_rate=0.1)
    factory("evaluation", run_id=run_id, kind="final", step=200, success_rate=0.75, success_ci_low=0.53,
            success_ci_high=0.89, policy_id=policy_id, converged=True, convergence_step=150,
            convergence_wall_s=42.0)
    factory("evaluation", run_id=run_id, kind="periodic", step=300, success_rate=0.2)
    body = client.get(f"/api/v1/runs/{run_id}/evaluation", headers=auth["read"]).json()
    assert body["success_rate"] == 0.75 and body["success_ci"] == [0.53, 0.89] and body["n"] == 20
    assert body["policy_id"] == policy_id and body["time_to_convergence_steps"] == 150
    assert body["pc_success"] == 75.0 and body["mean_reward"] == body["avg_sum_reward"] == 512.5
    listing = client.get(f"/api/v1/runs/{run_id}/evaluations", headers=auth["read"]).json()
    assert listing["count"] == 3 and [e["step"] for e in listing["data"]] == [100, 200, 300]


def test_run_without_evaluation_is_404(client, auth, factory):
    run_id = factory("run")
    response = client.get(f"/api/v1/runs/{run_id}/evaluation", headers=auth["read"])
    assert response.status_code == 404 and response.json()["error"]["message"] == "Run has no evaluation yet."
    assert client.get(f"/api/v1/runs/{run_id}/evaluation").status_code == 401


def test_success_table_aggregates_seeds(client, auth, factory):
    for seed, rate in enumerate([0.6, 0.8]):
        factory("evaluation", run_id=factory("run", algorithm="cl-sac", task="ball", seed=seed), success_rate=rate)
    factory("evaluation", run_id=factory("run", algorithm="sac", task="ball"), success_rate=0.1)
    body = client.get("/api/v1/evaluations/table", headers=auth["read"]).json()
    cells = {(c["task"], c["algorithm"]): c for c in body["data"]}
    assert body["count"] == 2 and cells[("ball", "cl-sac")]["runs"] == 2
    assert abs(cells[("ball", "cl-sac")]["mean"] - 0.7) < 1e-9 and cells[("ball", "sac")]["mean"] == 0.1
