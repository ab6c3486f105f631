"""Protocol errors and the one place that maps exceptions to error codes and WebSocket close codes."""

from __future__ import annotations

from pydantic import ValidationError

CLOSE_POLICY = 1008  # policy violation: auth, protocol order, too many errors, slow consumer
CLOSE_TOO_BIG = 1009  # message over the size limit
CLOSE_UNSUPPORTED = 1003  # unsupported data (protocol version, payload encoding)


class ProtocolError(Exception):
    """A client mistake: reported as `error {code, message, seq}`; fatal when `close_code` is set."""

    def __init__(self, code: str, message: str, *, seq: int | None = None, close_code: int | None = None) -> None:
        super().__init__(message)
        self.code, self.message, self.seq, self.close_code = code, message, seq, close_code


def from_exception(exc: Exception, seq: int | None = None) -> ProtocolError:
    """Map any exception raised while handling a message to a ProtocolError."""
    if isinstance(exc, ProtocolError):
        return exc
    if isinstance(exc, ValidationError):
        return _from_validation(exc, seq)
    return ProtocolError("internal_error", f"{type(exc).__name__}: {exc}"[:200], seq=seq)


def _from_validation(exc: ValidationError, seq: int | None) -> ProtocolError:
    err = exc.errors(include_url=False)[0]
    kind, loc = err["type"], ".".join(str(p) for p in err["loc"])
    if kind in ("json_invalid", "json_type"):
        return ProtocolError("invalid_format", f"not valid JSON: {err['msg']}", seq=seq)
    if kind == "union_tag_invalid":
        return ProtocolError("unknown_type", f"unknown message type {err.get('input', {}).get('type')!r}"
                             if isinstance(err.get("input"), dict) else "unknown message type", seq=seq)
    if kind == "union_tag_not_found":
        return ProtocolError("invalid_message", "message has no 'type' field", seq=seq)
    if kind == "missing":
        return ProtocolError("missing_field", f"missing field {loc!r}", seq=seq)
    if kind in ("model_type", "dict_type") and not err["loc"]:
        return ProtocolError("invalid_format", "a message must be a JSON object / msgpack map", seq=seq)
    return ProtocolError("invalid_message", f"{loc}: {err['msg']}", seq=seq)
