"""Teleop protocol v1: every message as one pydantic discriminated union, validated by one TypeAdapter.

Client messages are validated with `CLIENT_ADAPTER` (built once at import); server messages are plain
dicts built by `server_message`, documented by the `Server*` models (used for the JSON Schemas).
"""

from __future__ import annotations

from typing import Annotated, Any, Literal, NotRequired

from pydantic import BaseModel, ConfigDict, Field, TypeAdapter
from typing_extensions import TypedDict

PROTOCOL_VERSION = "1.0"
PATH = "/v1/teleop"
MAX_MESSAGE_BYTES = 64 * 1024
ACK_EVERY = 3
HELLO_TIMEOUT_S = 10.0
HEARTBEAT_TIMEOUT_S = 0.5
MAX_FRAME_AGE_S = 0.15
MAX_POSITION_M = 10.0
QUAT_NORM_TOLERANCE = 0.01

JointSetName = Literal["openxr26", "mrtk2", "xrhands", "webxr25", "arkit27"]
FrameName = Literal["openxr", "unity"]
Side = Literal["left", "right"]


class _Msg(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Pose(_Msg):
    """A rigid transform: position (m) and unit quaternion (x, y, z, w)."""

    p: tuple[float, float, float]
    q: tuple[float, float, float, float]


class Joint(TypedDict):
    """One tracked hand joint in the declared frame; `flags` are XrSpaceLocationFlags (default 15: all valid).

    A TypedDict rather than a model: 52 joints per frame at 90 Hz x 50 headsets makes this the hot path.
    """

    __pydantic_config__ = ConfigDict(extra="forbid")  # type: ignore[misc]
    p: tuple[float, float, float]
    q: tuple[float, float, float, float]
    r: NotRequired[float]
    flags: NotRequired[Annotated[int, Field(ge=0, le=15)]]


class Hand(TypedDict):
    __pydantic_config__ = ConfigDict(extra="forbid")  # type: ignore[misc]
    joints: list[Joint]


class Hello(_Msg):
    type: Literal["hello"]
    protocol: str
    device: str = Field(min_length=1, max_length=64)
    joint_set: JointSetName
    frame: FrameName
    rate_hz: float = Field(gt=0, le=1000)
    token: str | None = None


class Calibrate(_Msg):
    type: Literal["calibrate"]
    transform: Pose | None = None
    use_stored: bool = False


class StartEpisode(_Msg):
    type: Literal["start_episode"]
    dataset: str = Field(min_length=1, max_length=128)
    task: str = Field(min_length=1, max_length=32)
    notes: str = ""
    control: Literal["realtime", "lockstep", "none"] = "realtime"
    frames_per_step: int = Field(default=1, ge=1, le=100)
    seed: int | None = Field(default=None, ge=0, lt=2**31)


class HandFrame(_Msg):
    type: Literal["hand_frame"]
    seq: int = Field(ge=0, lt=2**63)
    t_client_ns: int = Field(ge=0, lt=2**63)
    hands: dict[Side, Hand]
    head: Pose | None = None


class Clutch(_Msg):
    type: Literal["clutch"]
    engaged: bool


class Label(_Msg):
    type: Literal["label"]
    label: Literal["success", "failure", "discard"]
    notes: str = ""


class EndEpisode(_Msg):
    type: Literal["end_episode"]


class Ping(_Msg):
    type: Literal["ping"]
    t_client_ns: int | None = None


ClientMessage = Annotated[Hello | Calibrate | StartEpisode | HandFrame | Clutch | Label | EndEpisode | Ping,
                          Field(discriminator="type")]
CLIENT_ADAPTER: TypeAdapter[ClientMessage] = TypeAdapter(ClientMessage)


# -- server -> client (documentation models; the server sends plain dicts of the same shape) -------------
class Welcome(_Msg):
    type: Literal["welcome"]
    protocol: str
    session_id: str
    server_time_ns: int
    limits: dict[str, float]


class Ack(_Msg):
    type: Literal["ack"]
    last_seq: int
    t_server_ns: int


class EpisodeStarted(_Msg):
    type: Literal["episode_started"]
    dataset: str
    task: str
    seed: int
    control: str
    control_hz: float


class RobotState(_Msg):
    type: Literal["robot_state"]
    step: int
    t_server_ns: int
    arm_q: list[float]
    ee: Pose
    hand: list[float]
    object: Pose
    action: list[float]
    reward: float
    events: dict[str, bool]
    hold: str | None
    done: bool


class EpisodeSaved(_Msg):
    type: Literal["episode_saved"]
    episode_id: int
    steps: int
    hand_frames: int
    status: str
    label: str


class Error(_Msg):
    type: Literal["error"]
    code: str
    message: str
    seq: int | None


class Calibrated(_Msg):
    type: Literal["calibrated"]
    transform: Pose


class Labelled(_Msg):
    type: Literal["labelled"]
    episode_id: int
    label: str


class Pong(_Msg):
    type: Literal["pong"]
    t_client_ns: int | None
    t_server_ns: int


ServerMessage = Annotated[Welcome | Ack | EpisodeStarted | Calibrated | RobotState | EpisodeSaved | Labelled
                          | Error | Pong,
                          Field(discriminator="type")]


def server_message(kind: str, **fields: Any) -> dict[str, Any]:
    """A server message as a plain dict (cheap to encode as JSON or msgpack)."""
    return {"type": kind, **fields}


def json_schemas() -> dict[str, Any]:
    """JSON Schema of every client and server message (printed into docs/protocol.md)."""
    return {"client": CLIENT_ADAPTER.json_schema(), "server": TypeAdapter(ServerMessage).json_schema()}
