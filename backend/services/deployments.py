"""Deployments: push a policy to a robot in a background thread and track the record's state.

pending -> active (policy loaded) | failed; the newest active deployment of a robot is its current one;
rolling back marks it rolled_back and pushes the previous deployment's policy again as a new record.
"""

from __future__ import annotations

import logging
import threading

from sqlalchemy import select
from sqlalchemy.orm import Session

from backend.db.base import utcnow
from backend.db.engine import get_sessionmaker
from backend.db.models import Deployment, DeploymentStatus, Policy, RobotEndpoint
from backend.services.artifacts import read_weights
from backend.services.robot_client import RobotClient, RobotError

log = logging.getLogger(__name__)


def current_deployment(session: Session, robot_id: int) -> Deployment | None:
    """The robot's newest active deployment."""
    return session.scalar(select(Deployment).where(Deployment.robot_id == robot_id,
                                                   Deployment.status == DeploymentStatus.active.value)
                          .order_by(Deployment.id.desc()).limit(1))


def create_deployment(session: Session, *, robot: RobotEndpoint, policy_id: int,
                      previous_id: int | None) -> Deployment:
    """Insert a pending deployment and commit it."""
    deployment = Deployment(robot_id=robot.id, policy_id=policy_id, previous_id=previous_id,
                            status=DeploymentStatus.pending.value)
    session.add(deployment)
    session.commit()
    return deployment


def start_push(deployment_id: int, *, eval_episodes: int, seed: int) -> threading.Thread:
    """Push in a daemon thread so the request returns with `pending` at once."""
    thread = threading.Thread(target=push, args=(deployment_id,), kwargs={"eval_episodes": eval_episodes,
                              "seed": seed}, name=f"deploy-{deployment_id}", daemon=True)
    thread.start()
    return thread


def push(deployment_id: int, *, eval_episodes: int, seed: int) -> None:
    """Send the policy; mark active or failed; then run and count evaluation episodes on the robot."""
    with get_sessionmaker()() as session:
        deployment = session.get(Deployment, deployment_id)
        robot = session.get(RobotEndpoint, deployment.robot_id)
        policy = session.get(Policy, deployment.policy_id)
        try:
            weights = read_weights(policy)
        except OSError as exc:
            _fail(session, deployment, robot, f"policy artifact unreadable: {exc}")
            return
        try:
            with RobotClient(robot.url, robot.token) as client:
                client.load_policy(weights, policy.config)
                deployment.status = DeploymentStatus.active.value
                robot.status, robot.last_seen_at = "online", utcnow()
                session.commit()
                if eval_episodes > 0:
                    _evaluate(session, client, deployment, eval_episodes, seed)
        except RobotError as exc:
            if deployment.status == DeploymentStatus.pending.value:
                _fail(session, deployment, robot, str(exc))
            else:
                deployment.error = f"evaluation stopped: {exc}"
                session.commit()


def _evaluate(session: Session, client: RobotClient, deployment: Deployment, n: int, seed: int) -> None:
    def on_episode(message: dict[str, object]) -> None:
        deployment.episodes += 1
        deployment.successes += int(bool(message.get("success")))
        session.commit()

    result = client.run_episodes(n, seed, on_episode=on_episode)
    if "episodes" in result and "successes" in result:
        deployment.episodes, deployment.successes = int(result["episodes"]), int(result["successes"])
    session.commit()


def _fail(session: Session, deployment: Deployment, robot: RobotEndpoint, error: str) -> None:
    log.warning("deployment %s failed: %s", deployment.id, error)
    deployment.status, deployment.error = DeploymentStatus.failed.value, error[:2000]
    if "cannot reach" in error:
        robot.status = "unreachable"
    session.commit()


def robot_status(robot: RobotEndpoint, timeout: float = 5.0) -> dict[str, object]:
    """Ask the robot for `status`; raises RobotError when it does not answer."""
    with RobotClient(robot.url, robot.token, timeout=timeout) as client:
        return client.status()
