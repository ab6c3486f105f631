"""Robot endpoints: register (token kept, never returned), health, deploy a policy, run evaluation episodes,
roll back."""

from __future__ import annotations

from fastapi import APIRouter, Depends
from sqlalchemy import func, select
from sqlalchemy.orm import Session

from backend.api.deps import PageDep, PathId, SessionDep, require_scope
from backend.api.errors import ApiError, ErrorField, ErrorResponse
from backend.db.base import utcnow
from backend.db.models import Deployment, DeploymentStatus, Policy, RobotEndpoint, Scope
from backend.schemas.robots import (
    DeploymentCreate,
    DeploymentPublic,
    DeploymentsPublic,
    EpisodesCreate,
    RobotCreate,
    RobotHealth,
    RobotPublic,
    RobotsPublic,
    RollbackCreate,
)
from backend.services import deployments as service
from backend.services.robot_client import RobotError

router = APIRouter(tags=["robots"], responses={403: {"model": ErrorResponse}, 404: {"model": ErrorResponse}})
read = [Depends(require_scope(Scope.read))]
write = [Depends(require_scope(Scope.write))]
admin = [Depends(require_scope(Scope.admin))]


def deployment_public(deployment: Deployment) -> DeploymentPublic:
    """A deployment with its success rate over the robot's evaluation episodes so far."""
    rate = deployment.successes / deployment.episodes if deployment.episodes else None
    return DeploymentPublic.model_validate(deployment).model_copy(update={"success_rate": rate})


def _robot_public(session: Session, robot: RobotEndpoint) -> RobotPublic:
    current = service.current_deployment(session, robot.id)
    return RobotPublic(id=robot.id, name=robot.name, url=robot.url, has_token=bool(robot.token), task=robot.task,
                       status=robot.status, last_seen_at=robot.last_seen_at, created_at=robot.created_at,
                       current=deployment_public(current) if current else None)


def _get(session: Session, robot_id: int) -> RobotEndpoint:
    robot = session.get(RobotEndpoint, robot_id)
    if robot is None:
        raise ApiError(404, "not_found", "Robot not found.")
    return robot


def _no_push_in_flight(session: Session, robot_id: int) -> None:
    pending = session.scalar(select(func.count()).select_from(Deployment).where(
        Deployment.robot_id == robot_id, Deployment.status == DeploymentStatus.pending.value))
    if pending:
        raise ApiError(409, "conflict", "A deployment to this robot is in progress.")


@router.post("/robots", response_model=RobotPublic, status_code=201, dependencies=admin,
             responses={409: {"model": ErrorResponse}})
def register_robot(body: RobotCreate, session: SessionDep) -> RobotPublic:
    """Register a robot endpoint by URL and token."""
    if session.scalar(select(RobotEndpoint.id).where(RobotEndpoint.name == body.name)) is not None:
        raise ApiError(409, "conflict", "A robot with this name is already registered.")
    robot = RobotEndpoint(name=body.name, url=body.url, token=body.token, task=body.task)
    session.add(robot)
    session.commit()
    return _robot_public(session, robot)


@router.get("/robots", response_model=RobotsPublic, dependencies=read)
def list_robots(session: SessionDep, page: PageDep) -> RobotsPublic:
    """Robots with what each runs now."""
    count = session.scalar(select(func.count()).select_from(RobotEndpoint))
    rows = session.scalars(select(RobotEndpoint).order_by(RobotEndpoint.id).limit(page.limit).offset(page.offset))
    return RobotsPublic(data=[_robot_public(session, r) for r in rows], count=count)


@router.get("/robots/{robot_id}", response_model=RobotPublic, dependencies=read)
def get_robot(robot_id: PathId, session: SessionDep) -> RobotPublic:
    """One robot and its current deployment."""
    return _robot_public(session, _get(session, robot_id))


@router.get("/robots/{robot_id}/health", response_model=RobotHealth, dependencies=read)
def robot_health(robot_id: PathId, session: SessionDep) -> RobotHealth:
    """Ask the robot for its status now (ok false with the reason when it does not answer)."""
    robot = _get(session, robot_id)
    try:
        detail = service.robot_status(robot)
    except RobotError as exc:
        robot.status = "unreachable"
        session.commit()
        return RobotHealth(robot_id=robot.id, ok=False, status=robot.status, error=str(exc))
    robot.status, robot.last_seen_at = "online", utcnow()
    session.commit()
    detail = {k: v for k, v in detail.items() if k != "type"}
    return RobotHealth(robot_id=robot.id, ok=True, status=robot.status, detail=detail)


@router.post("/robots/{robot_id}/deployments", response_model=DeploymentPublic, status_code=202,
             dependencies=admin, responses={409: {"model": ErrorResponse}})
def deploy_policy(robot_id: PathId, body: DeploymentCreate, session: SessionDep) -> DeploymentPublic:
    """Push a policy to the robot in the background; answers at once with the pending deployment."""
    robot = _get(session, robot_id)
    if session.get(Policy, body.policy_id) is None:
        raise ApiError(422, "invalid_input", "Unknown policy.",
                       [ErrorField(loc=["body", "policy_id"], message="Unknown policy.")])
    _no_push_in_flight(session, robot_id)
    current = service.current_deployment(session, robot_id)
    deployment = service.create_deployment(session, robot=robot, policy_id=body.policy_id,
                                           previous_id=current.id if current else None)
    service.start_push(deployment.id, eval_episodes=body.eval_episodes, seed=body.seed)
    return deployment_public(deployment)


@router.post("/robots/{robot_id}/rollback", response_model=DeploymentPublic, status_code=202,
             dependencies=admin, responses={409: {"model": ErrorResponse}})
def rollback(robot_id: PathId, session: SessionDep, body: RollbackCreate | None = None) -> DeploymentPublic:
    """Mark the current deployment rolled_back and push the previous one's policy again."""
    robot = _get(session, robot_id)
    _no_push_in_flight(session, robot_id)
    current = service.current_deployment(session, robot_id)
    previous = session.get(Deployment, current.previous_id) if current and current.previous_id else None
    if previous is None:
        raise ApiError(409, "conflict", "Nothing to roll back to.")
    current.status = DeploymentStatus.rolled_back.value
    session.commit()
    deployment = service.create_deployment(session, robot=robot, policy_id=previous.policy_id,
                                           previous_id=previous.previous_id)
    body = body or RollbackCreate()
    service.start_push(deployment.id, eval_episodes=body.eval_episodes, seed=body.seed)
    return deployment_public(deployment)


@router.get("/robots/{robot_id}/deployments", response_model=DeploymentsPublic, dependencies=read)
def list_robot_deployments(robot_id: PathId, session: SessionDep, page: PageDep) -> DeploymentsPublic:
    """The robot's deployments, newest first."""
    _get(session, robot_id)
    query = select(Deployment).where(Deployment.robot_id == robot_id)
    count = session.scalar(select(func.count()).select_from(query.subquery()))
    rows = session.scalars(query.order_by(Deployment.id.desc()).limit(page.limit).offset(page.offset))
    return DeploymentsPublic(data=[deployment_public(d) for d in rows], count=count)


@router.get("/deployments/{deployment_id}", response_model=DeploymentPublic, dependencies=read)
def get_deployment(deployment_id: PathId, session: SessionDep) -> DeploymentPublic:
    """One deployment: state, error, evaluation episodes and successes."""
    deployment = session.get(Deployment, deployment_id)
    if deployment is None:
        raise ApiError(404, "not_found", "Deployment not found.")
    return deployment_public(deployment)


@router.post("/deployments/{deployment_id}/episodes", response_model=DeploymentPublic, status_code=202,
             dependencies=write, responses={409: {"model": ErrorResponse}})
def run_deployment_episodes(deployment_id: PathId, body: EpisodesCreate, session: SessionDep) -> DeploymentPublic:
    """Run `n` more evaluation episodes of the active deployment on its robot (counts accumulate)."""
    deployment = session.get(Deployment, deployment_id)
    if deployment is None:
        raise ApiError(404, "not_found", "Deployment not found.")
    if deployment.status != DeploymentStatus.active.value:
        raise ApiError(409, "conflict", "Only the active deployment can run episodes.")
    service.start_evaluation(deployment.id, n=body.n, seed=body.seed)
    return deployment_public(deployment)
