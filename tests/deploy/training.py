"""Train a tiny behaviour-cloning policy as a real Celery job, over REST, for the deployment tests."""

from __future__ import annotations

from pathlib import Path

import httpx

from tests.utils.processes import start_worker, stop_process, wait_for
from worker.jobs.expert_dataset import record_expert_dataset

TINY_BC = {"hidden_sizes": [32, 32], "batch_size": 32, "eval_every": 150, "eval_episodes": 2,
           "checkpoint_every": 100, "log_every": 50, "torch_threads": 1, "bc_updates": 100}


def train_tiny_bc_policy(api: httpx.Client, headers: dict[str, str], env: dict[str, str], log_dir: Path,
                         *, dataset: str = "d") -> dict:
    """Record 3 scripted-expert demos, train BC on them with a real worker, and return the policy (REST JSON)."""
    record_expert_dataset("bottle", dataset, episodes=3)
    worker = start_worker(env, log_dir, "trainer")
    try:
        response = api.post("/api/v1/runs", headers=headers, json={
            "algorithm": "bc", "task": "bottle", "dataset": dataset, "seed": 1, "budget_steps": 100,
            "overrides": TINY_BC, "name": "bc-bottle-tiny"})
        assert response.status_code == 201, response.text
        run_id = response.json()["data"][0]["id"]

        def finished() -> bool:
            return api.get(f"/api/v1/runs/{run_id}", headers=headers).json()["status"] in (
                "succeeded", "failed", "cancelled")

        wait_for(finished, timeout=120, what=f"training run {run_id}", interval=0.5)
    finally:
        stop_process(worker)
    run = api.get(f"/api/v1/runs/{run_id}", headers=headers).json()
    assert run["status"] == "succeeded", run
    policies = api.get("/api/v1/policies", params={"run_id": run_id}, headers=headers).json()["data"]
    assert len(policies) == 1, policies
    return policies[0]
