"""Teleop protocol v1: every message as a msgspec Struct; client messages are one tagged union.

Client messages are decoded straight from the wire bytes by `codec` with strict types (no coercion:
`"12"` is not an int, `1` is not a bool, `8.0` is not an int; an int is a float), in one C pass.
Server messages are plain dicts, documented by the server Structs below (used for the JSON Schemas).
"""

from __future__ import annotations

from typing import Annotated, Any, ClassVar, Literal

import msgspec
from msgspec import Meta, Struct

PROTOCOL_VERSION = "1.0"
PATH = "/v1/teleop"
MAX_MESSAGE_BYTES = 64 * 1024
ACK_EVERY = 3
HELLO_TIMEOUT_S = 10.0
HEARTBEAT_TIMEOUT_S = 0.5
MAX_FRAME_AGE_S = 0.15
OVERLOAD_AGE_S = MAX_FRAME_AGE_S  # while behind, older frames are dropped (flow control, gateway/flow.py)
MAX_POSITION_M = 10.0
QUAT_NORM_TOLERANCE = 0.01

JointSetName = Literal["openxr26", "mrtk2", "xrhands", "webxr25", "arkit27"]
FrameName = Literal["openxr", "unity"]
Side = Literal["left", "right"]
Int64 = Annotated[int, Meta(ge=0, le=2**63 - 1)]
Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


class _Msg(Struct, forbid_unknown_fields=True, frozen=True, tag_field="type"):
    """A client message: unknown fields are rejected; `type` is the tag."""


class Pose(Struct, forbid_unknown_fields=True, frozen=True, gc=False):
    """A rigid transform: position (m) and unit quaternion (x, y, z, w)."""

    p: Vec3
    q: Quat


class Joint(Struct, forbid_unknown_fields=True, frozen=True, gc=False):
    """One tracked hand joint in the declared frame; `flags` are XrSpaceLocationFlags (default 15: all valid)."""

    p: Vec3
    q: Quat
    r: float = 0.0
    flags: Annotated[int, Meta(ge=0, le=15)] = 15


class Hand(Struct, forbid_unknown_fields=True, frozen=True, gc=False):
    joints: list[Joint]


class Hello(_Msg, tag="hello"):
    type: ClassVar[str] = "hello"
    protocol: str
    device: Annotated[str, Meta(min_length=1, max_length=64)]
    joint_set: JointSetName
    frame: FrameName
    rate_hz: Annotated[float, Meta(gt=0, le=1000)]
    token: str | None = None


class Calibrate(_Msg, tag="calibrate"):
    type: ClassVar[str] = "calibrate"
    transform: Pose | None = None
    use_stored: bool = False


class StartEpisode(_Msg, tag="start_episode"):
    type: ClassVar[str] = "start_episode"
    dataset: Annotated[str, Meta(min_length=1, max_length=128)]
    task: Annotated[str, Meta(min_length=1, max_length=32)]
    notes: str = ""
    control: Literal["realtime", "lockstep", "none"] = "realtime"
    frames_per_step: Annotated[int, Meta(ge=1, le=100)] = 1
    seed: Annotated[int, Meta(ge=0, le=2**31 - 1)] | None = None


class HandFrame(_Msg, tag="hand_frame", gc=False):
    type: ClassVar[str] = "hand_frame"
    seq: Int64
    t_client_ns: Int64
    hands: dict[Side, Hand]
    head: Pose | None = None


class HandFrameBlock(_Msg, tag="hand_frame", gc=False):
    """`HandFrame` with its `hands` map left as bytes, for gateway/hand_blocks.py (the decoder's fast path)."""

    type: ClassVar[str] = "hand_frame"
    seq: Int64
    t_client_ns: Int64
    hands: msgspec.Raw
    head: Pose | None = None


class Clutch(_Msg, tag="clutch"):
    type: ClassVar[str] = "clutch"
    engaged: bool


class Label(_Msg, tag="label"):
    type: ClassVar[str] = "label"
    label: Literal["success", "failure", "discard"]
    notes: str = ""


class EndEpisode(_Msg, tag="end_episode"):
    type: ClassVar[str] = "end_episode"


class Ping(_Msg, tag="ping"):
    type: ClassVar[str] = "ping"
    t_client_ns: int | None = None


ClientMessage = Hello | Calibrate | StartEpisode | HandFrame | Clutch | Label | EndEpisode | Ping
BlockMessage = Hello | Calibrate | StartEpisode | HandFrameBlock | Clutch | Label | EndEpisode | Ping


# -- server -> client (documentation models; the server sends plain dicts of the same shape) -------------
class _ServerMsg(Struct, tag_field="type"):
    """A server message: clients must ignore unknown fields and unknown types."""


class Welcome(_ServerMsg, tag="welcome"):
    protocol: str
    session_id: str
    server_time_ns: int
    limits: dict[str, float]


class Ack(_ServerMsg, tag="ack"):
    """Every ACK_EVERY accepted frames; `age_ms`: how late frame `last_seq` arrived (its age as in 1.6, in ms)."""

    last_seq: int
    t_server_ns: int
    age_ms: float


class FramesDropped(_ServerMsg, tag="frames_dropped"):
    """Flow control: frames `first_seq`..`last_seq` that arrived were `count` frames too old to keep."""

    first_seq: int
    last_seq: int
    count: int
    max_age_s: float


class EpisodeStarted(_ServerMsg, tag="episode_started"):
    dataset: str
    task: str
    seed: int
    control: str
    control_hz: float


class RobotState(_ServerMsg, tag="robot_state"):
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


class EpisodeSaved(_ServerMsg, tag="episode_saved"):
    episode_id: int
    steps: int
    hand_frames: int
    status: str
    label: str


class Error(_ServerMsg, tag="error"):
    code: str
    message: str
    seq: int | None


class Calibrated(_ServerMsg, tag="calibrated"):
    transform: Pose


class Labelled(_ServerMsg, tag="labelled"):
    episode_id: int
    label: str


class Pong(_ServerMsg, tag="pong"):
    t_client_ns: int | None
    t_server_ns: int


ServerMessage = (Welcome | Ack | FramesDropped | EpisodeStarted | Calibrated | RobotState | EpisodeSaved | Labelled
                 | Error | Pong)


def json_schemas() -> dict[str, Any]:
    """JSON Schema of every client and server message (printed into docs/protocol.md)."""
    return {"client": msgspec.json.schema(ClientMessage), "server": msgspec.json.schema(ServerMessage)}
