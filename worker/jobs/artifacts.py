"""Where a run's files live under DEXLAB_DATA_DIR, and registering exported policies."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from sqlalchemy.orm import Session

from backend.config import get_settings
from backend.db.models import Policy, Run


def run_dir(run_id: int) -> Path:
    """Directory of one run's checkpoints and outputs."""
    return Path(get_settings().data_dir) / "runs" / str(run_id)


def policy_paths(sha256: str) -> tuple[Path, Path]:
    """(weights, config) paths of a policy, addressed by the sha256 of its weights."""
    root = Path(get_settings().data_dir) / "policies"
    return root / f"{sha256}.safetensors", root / f"{sha256}.json"


def register_policy(session: Session, run: Run, weights: bytes, config: dict[str, Any]) -> Policy:
    """Write a policy's safetensors weights and JSON config, and add its row."""
    from worker.learn.policy import sha256 as digest

    sha = digest(weights)
    weights_path, config_path = policy_paths(sha)
    weights_path.parent.mkdir(parents=True, exist_ok=True)
    weights_path.write_bytes(weights)
    config_path.write_text(json.dumps(config, indent=2))
    policy = Policy(name=f"{run.name or run.algorithm}-run{run.id}", run_id=run.id, algorithm=run.algorithm,
                    task=run.task, artifact_uri=weights_path.resolve().as_uri(), sha256=sha,
                    size_bytes=len(weights), format="safetensors+json", config=config)
    session.add(policy)
    session.flush()
    return policy


def read_policy(policy: Policy) -> tuple[bytes, dict[str, Any]]:
    """The weights and config of a stored policy, checked against its sha256."""
    from worker.learn.policy import sha256 as digest

    weights_path, config_path = policy_paths(policy.sha256)
    weights = weights_path.read_bytes()
    if digest(weights) != policy.sha256:
        raise ValueError(f"policy {policy.id}: weights do not match sha256 {policy.sha256}")
    return weights, json.loads(config_path.read_text())
