"""Robot protocol v1 client messages: one discriminated union, validated by one TypeAdapter."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, TypeAdapter

PATH = "/v1/robot"
MAX_MESSAGE_BYTES = 32 * 1024 * 1024  # load_policy carries base64 weights
MAX_EPISODES = 1000


class _Msg(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Hello(_Msg):
    type: Literal["hello"]
    protocol: str
    client: str = ""
    token: str | None = None


class Reset(_Msg):
    type: Literal["reset"]
    seed: int | None = Field(default=None, ge=0, lt=2**31)


class Command(_Msg):
    type: Literal["command"]
    action: list[float] = Field(min_length=8, max_length=8)


class Stop(_Msg):
    type: Literal["stop"]


class LoadPolicy(_Msg):
    type: Literal["load_policy"]
    weights_b64: str
    config: dict[str, Any]
    sha256: str = Field(pattern="^[0-9a-f]{64}$")


class RunEpisodes(_Msg):
    type: Literal["run_episodes"]
    n: int = Field(ge=1, le=MAX_EPISODES)
    seed: int = Field(default=0, ge=0, lt=2**31)


class Status(_Msg):
    type: Literal["status"]


class Ping(_Msg):
    type: Literal["ping"]
    t_client_ns: int | None = None


RobotMessage = Annotated[Hello | Reset | Command | Stop | LoadPolicy | RunEpisodes | Status | Ping,
                         Field(discriminator="type")]
ROBOT_ADAPTER: TypeAdapter[RobotMessage] = TypeAdapter(RobotMessage)
