"""Wire encodings: JSON text frames and msgpack binary frames carry the same messages.

Both are decoded by msgspec straight into the protocol's Structs, strictly typed, in one C pass; a
`hand_frame` then becomes `HandFrameData` (its arrays). A msgpack `hand_frame` whose `hands` bytes match
a reference layout exactly skips the per-number Structs (gateway/hand_blocks.py); anything else, and
every error, takes the strict decode. Every decode failure is a `ProtocolError` with the documented code.
"""

from __future__ import annotations

import json
import re
from typing import Any

import msgpack
import msgspec

from gateway import hand_blocks, hand_frames
from gateway.errors import ProtocolError
from gateway.hand_frames import HandFrameData
from gateway.protocol import BlockMessage, ClientMessage, HandFrame, HandFrameBlock

_MSGPACK = msgspec.msgpack.Decoder(ClientMessage)
_MSGPACK_BLOCK = msgspec.msgpack.Decoder(BlockMessage)
_JSON = msgspec.json.Decoder(ClientMessage)
_AT = re.compile(r"^(?P<what>.*?)(?: - at `(?P<path>\$[^`]*)`)?$", re.S)
_NOT_AN_OBJECT = "a message must be a JSON object / msgpack map"


def decode(raw: str | bytes) -> ClientMessage | HandFrameData:
    """Validate one frame: text is JSON, bytes are msgpack; a `hand_frame` comes back as its arrays."""
    if not isinstance(raw, str):
        try:
            msg = _MSGPACK_BLOCK.decode(raw)
        except msgspec.DecodeError:
            pass  # the strict decode below reports it
        else:
            if type(msg) is not HandFrameBlock:
                return msg
            block = hand_blocks.read(msg.hands)
            if block is not None:
                return hand_frames.from_block(msg, *block)
    return decode_strict(raw)


def decode_strict(raw: str | bytes) -> ClientMessage | HandFrameData:
    """`decode` through the Structs alone (what the fast path's result must always equal)."""
    try:
        msg = _JSON.decode(raw) if isinstance(raw, str) else _MSGPACK.decode(raw)
    except msgspec.ValidationError as exc:
        raise _validation_error(str(exc), peek_seq(raw)) from None
    except msgspec.DecodeError as exc:
        msg = _lenient_json(raw) if isinstance(raw, str) else None
        if msg is None:
            raise ProtocolError("invalid_format", f"not valid {'JSON' if isinstance(raw, str) else 'msgpack'}: "
                                f"{exc}"[:200]) from None
    return hand_frames.from_struct(msg) if type(msg) is HandFrame else msg


def _lenient_json(raw: str) -> ClientMessage | None:
    """JSON that only strict parsers refuse (the NaN and Infinity literals some encoders write), validated
    with the same strict types, so that a NaN in a pose is reported as `non_finite`; None if not JSON."""
    try:
        obj = json.loads(raw)
    except ValueError:
        return None
    try:
        return msgspec.convert(obj, ClientMessage)
    except msgspec.ValidationError as err:
        raise _validation_error(str(err), peek_seq(raw)) from None


def _validation_error(text: str, seq: int | None = None) -> ProtocolError:
    """The documented error code of a msgspec validation message (`what - at `$.path``)."""
    match = _AT.match(text)
    what, path = match["what"], match["path"]
    if path is None and what.startswith("Expected `object`"):
        return ProtocolError("invalid_format", _NOT_AN_OBJECT, seq=seq)
    if path is None and what == "Object missing required field `type`":
        return ProtocolError("invalid_message", "message has no 'type' field", seq=seq)
    if path == "$.type" and what.startswith("Invalid value"):
        return ProtocolError("unknown_type", f"unknown message type {what.removeprefix('Invalid value ')}", seq=seq)
    if what.startswith("Object missing required field"):
        field = what.rsplit(" ", 1)[-1].strip("`")
        return ProtocolError("missing_field", f"missing field {field!r} in {path or '$'}", seq=seq)
    return ProtocolError("invalid_message", f"{path or '$'}: {what}"[:200], seq=seq)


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
