"""Wire encodings: JSON text frames and msgpack binary frames carry the same messages."""

from __future__ import annotations

import json
from typing import Any

import msgpack

from gateway import hand_frames
from gateway.errors import ProtocolError
from gateway.hand_frames import HandFrameData
from gateway.protocol import CLIENT_ADAPTER, ClientMessage, HandFrame


def decode(raw: str | bytes) -> ClientMessage | HandFrameData:
    """Validate one frame: text is JSON (validated straight from the string), bytes are msgpack.

    A `hand_frame` comes back as `HandFrameData` (its arrays), from the fast path when it has the plain
    shape and from the pydantic model otherwise.
    """
    if isinstance(raw, str):
        msg = CLIENT_ADAPTER.validate_json(raw)
        return hand_frames.from_model(msg) if isinstance(msg, HandFrame) else msg
    try:
        obj = msgpack.unpackb(raw, raw=False, strict_map_key=True)
    except (ValueError, msgpack.UnpackException, TypeError) as exc:
        raise ProtocolError("invalid_format", f"not valid msgpack: {exc}"[:200]) from None
    if type(obj) is dict and obj.get("type") == "hand_frame":
        fast = hand_frames.parse(obj)
        if fast is not None:
            return fast
    msg = CLIENT_ADAPTER.validate_python(obj)
    return hand_frames.from_model(msg) if isinstance(msg, HandFrame) else msg


def encode(message: dict[str, Any], binary: bool) -> str | bytes:
    """Encode a server message in the client's encoding."""
    if binary:
        return msgpack.packb(message, use_bin_type=True)
    return json.dumps(message, separators=(",", ":"), allow_nan=False)


def peek_seq(raw: str | bytes) -> int | None:
    """Best-effort `seq` of a frame that failed validation (for the error reply)."""
    try:
        obj = json.loads(raw) if isinstance(raw, str) else msgpack.unpackb(raw, raw=False)
    except Exception:  # noqa: BLE001 - malformed input is expected here
        return None
    seq = obj.get("seq") if isinstance(obj, dict) else None
    return seq if isinstance(seq, int) and not isinstance(seq, bool) else None
