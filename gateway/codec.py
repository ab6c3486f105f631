"""Wire encodings: JSON text frames and msgpack binary frames carry the same messages."""

from __future__ import annotations

import json
from typing import Any

import msgpack

from gateway.errors import ProtocolError
from gateway.protocol import CLIENT_ADAPTER, ClientMessage


def decode(raw: str | bytes) -> ClientMessage:
    """Validate one frame: text is JSON (validated straight from the string), bytes are msgpack."""
    if isinstance(raw, str):
        return CLIENT_ADAPTER.validate_json(raw)
    try:
        obj = msgpack.unpackb(raw, raw=False, strict_map_key=True)
    except (ValueError, msgpack.UnpackException, TypeError) as exc:
        raise ProtocolError("invalid_format", f"not valid msgpack: {exc}"[:200]) from None
    return CLIENT_ADAPTER.validate_python(obj)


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
