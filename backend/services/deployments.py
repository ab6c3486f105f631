"""Deployments: push a policy to a robot in a background thread and track the record's state.

pending -> active (the robot confirmed `policy_loaded`) | failed. A robot has at most one active
deployment, its current one: when a push becomes active the one it replaces becomes superseded.
Rolling back marks the current one rolled_back and pushes the previous deployment's policy again as a
new record. Evaluation episodes run on the robot (`run_episodes`) and accumulate on the deployment.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Any, TypeVar

from sqlalchemy import select, update
from sqlalchemy.orm import Session

from backend.db.base import utcnow
from backend.db.engine import get_sessionmaker
from backend.db.models import Deployment, DeploymentStatus, Policy, RobotEndpoint
from backend.services.artifacts import read_weights
from backend.services.robot_client import RobotClient, RobotError

log = logging.getLogger(__name__)
T = TypeVar("T")

BUSY_WAIT_S = 120.0
"""How long a push or an evaluation waits for the robot to finish another evaluation (`busy`)."""
BUSY_POLL_S = 0.5


def current_deployment(session: Session, robot_id: int) -> Deployment | None:
    """The robot's active deployment (the newest, should two ever be active)."""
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
    return _start(push, deployment_id, f"deploy-{deployment_id}", eval_episodes=eval_episodes, seed=seed)


def start_evaluation(deployment_id: int, *, n: int, seed: int) -> threading.Thread:
    """Run `n` evaluation episodes of an active deployment in a daemon thread."""
    return _start(evaluate, deployment_id, f"evaluate-{deployment_id}", n=n, seed=seed)


def _start(target: Callable[..., None], deployment_id: int, name: str, **kwargs: int) -> threading.Thread:
    thread = threading.Thread(target=target, args=(deployment_id,), kwargs=kwargs, name=name, daemon=True)
    thread.start()
    return thread


def push(deployment_id: int, *, eval_episodes: int, seed: int) -> None:
    """Send the policy; mark active (superseding the previous one) or failed; then run evaluation episodes."""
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
                _seen(session, robot)
                if policy.task and client.task and policy.task != client.task:
                    _fail(session, deployment, robot, f"policy is for task {policy.task!r}, "
                                                      f"the robot runs {client.task!r}")
                    return
                # the robot checks the registered sha256, so a corrupted artifact is refused there
                _when_idle(lambda: client.load_policy(weights, policy.config, policy.sha256))
                _activate(session, deployment, robot)
                if eval_episodes > 0:
                    _evaluate(session, client, deployment, policy, eval_episodes, seed)
        except RobotError as exc:
            if deployment.status == DeploymentStatus.pending.value:
                _fail(session, deployment, robot, str(exc))
            else:
                _evaluation_stopped(session, deployment, exc)


def evaluate(deployment_id: int, *, n: int, seed: int) -> None:
    """Run `n` more evaluation episodes on the robot for an active deployment, adding to its counts."""
    with get_sessionmaker()() as session:
        deployment = session.get(Deployment, deployment_id)
        robot = session.get(RobotEndpoint, deployment.robot_id)
        policy = session.get(Policy, deployment.policy_id)
        try:
            with RobotClient(robot.url, robot.token) as client:
                _seen(session, robot)
                _evaluate(session, client, deployment, policy, n, seed)
        except RobotError as exc:
            _evaluation_stopped(session, deployment, exc)


def _when_idle(call: Callable[[], T]) -> T:
    """`call()`, retried while the robot answers `busy` (another evaluation), up to BUSY_WAIT_S."""
    deadline = time.monotonic() + BUSY_WAIT_S
    while True:
        try:
            return call()
        except RobotError as exc:
            if exc.code != "busy" or time.monotonic() > deadline:
                raise
        time.sleep(BUSY_POLL_S)


def _activate(session: Session, deployment: Deployment, robot: RobotEndpoint) -> None:
    session.execute(update(Deployment).where(Deployment.robot_id == robot.id, Deployment.id != deployment.id,
                                             Deployment.status == DeploymentStatus.active.value)
                    .values(status=DeploymentStatus.superseded.value, updated_at=utcnow()))
    deployment.status, deployment.error = DeploymentStatus.active.value, None
    session.commit()


def _evaluate(session: Session, client: RobotClient, deployment: Deployment, policy: Policy, n: int,
              seed: int) -> None:
    """Count each streamed `episode_result`; the `run_summary` has the final word."""
    base_episodes, base_successes = deployment.episodes, deployment.successes

    def on_episode(message: dict[str, Any]) -> None:
        deployment.episodes += 1
        deployment.successes += int(bool(message.get("success")))
        session.commit()

    summary = _when_idle(lambda: client.run_episodes(n, seed, on_episode=on_episode))
    deployment.episodes = base_episodes + int(summary["n"])
    deployment.successes = base_successes + int(summary["successes"])
    if summary.get("policy_sha256") != policy.sha256:
        deployment.error = (f"the robot evaluated policy {str(summary.get('policy_sha256'))[:12]}, "
                            f"not this deployment's {policy.sha256[:12]}")
    session.commit()


def _evaluation_stopped(session: Session, deployment: Deployment, exc: RobotError) -> None:
    session.rollback()
    deployment.error = f"evaluation stopped: {exc}"[:2000]
    session.commit()


def _seen(session: Session, robot: RobotEndpoint) -> None:
    robot.status, robot.last_seen_at = "online", utcnow()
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
        return {**client.status(), "welcome": {k: v for k, v in client.welcome.items() if k != "type"}}
