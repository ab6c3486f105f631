"""Robot endpoints and deployments of policies onto them."""

from __future__ import annotations

from datetime import datetime
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from backend.schemas.common import ORMModel


class RobotCreate(BaseModel):
    """Register a robot endpoint; its token is stored for the push and never returned."""

    model_config = ConfigDict(extra="forbid")

    name: str = Field(min_length=1, max_length=128)
    url: str = Field(pattern=r"^wss?://[^\s/]+(/\S*)?$", max_length=1024,
                     examples=["ws://robot-1.local:8766/v1/robot"])
    token: str = Field(default="", max_length=256)
    task: Literal["bottle", "ball", "drill"] | None = None


class DeploymentPublic(ORMModel):
    """One push of a policy to a robot: pending -> active | failed; active -> superseded | rolled_back."""

    id: int
    robot_id: int
    policy_id: int
    previous_id: int | None
    status: str
    error: str | None
    episodes: int
    successes: int
    success_rate: float | None = None
    created_at: datetime
    updated_at: datetime


class RobotPublic(ORMModel):
    """A robot endpoint (`has_token` instead of the token) and what runs on it now."""

    id: int
    name: str
    url: str
    has_token: bool
    task: str | None
    status: str
    last_seen_at: datetime | None
    created_at: datetime
    current: DeploymentPublic | None = None


class RobotsPublic(BaseModel):
    """A page of robots."""

    data: list[RobotPublic]
    count: int


class RobotHealth(BaseModel):
    """The robot's answer to `status` (or why it gave none)."""

    robot_id: int
    ok: bool
    status: str
    detail: dict[str, object] = {}
    error: str | None = None


class DeploymentCreate(BaseModel):
    """Push `policy_id`, then run `eval_episodes` seeded episodes on the robot."""

    model_config = ConfigDict(extra="forbid")

    policy_id: int = Field(ge=1, le=2**63 - 1)
    eval_episodes: int = Field(default=10, ge=0, le=1000)
    seed: int = Field(default=0, ge=0, le=2**31 - 1)


class RollbackCreate(BaseModel):
    """Roll back, then run `eval_episodes` seeded episodes of the re-activated policy."""

    model_config = ConfigDict(extra="forbid")

    eval_episodes: int = Field(default=0, ge=0, le=1000)
    seed: int = Field(default=0, ge=0, le=2**31 - 1)


class EpisodesCreate(BaseModel):
    """Run `n` more evaluation episodes (seeds seed..seed+n-1) of an active deployment on its robot."""

    model_config = ConfigDict(extra="forbid")

    n: int = Field(ge=1, le=1000)
    seed: int = Field(default=0, ge=0, le=2**31 - 1)


class DeploymentsPublic(BaseModel):
    """A page of deployments."""

    data: list[DeploymentPublic]
    count: int
