"""Every table of dexlab, importable from one place (Alembic reads `Base.metadata`)."""

from backend.db.base import Base
from backend.db.models.auth import ApiToken, Operator, Scope
from backend.db.models.data import Dataset, Episode, EpisodeArray, EpisodeLabel, EpisodeStatus
from backend.db.models.deploy import Deployment, DeploymentStatus, Policy, RobotEndpoint
from backend.db.models.training import ROLLUP_BLOCK, Evaluation, Metric, MetricRollup, Run, RunStatus, WorkerNode

__all__ = [
    "ROLLUP_BLOCK",
    "ApiToken",
    "Base",
    "Dataset",
    "Deployment",
    "DeploymentStatus",
    "Episode",
    "EpisodeArray",
    "EpisodeLabel",
    "EpisodeStatus",
    "Evaluation",
    "Metric",
    "MetricRollup",
    "Operator",
    "Policy",
    "RobotEndpoint",
    "Run",
    "RunStatus",
    "Scope",
    "WorkerNode",
]
