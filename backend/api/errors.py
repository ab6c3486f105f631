"""One error schema everywhere: `{"error": {"code", "message", "fields"}}`."""

from __future__ import annotations

from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import BaseModel
from starlette.exceptions import HTTPException as StarletteHTTPException


class ErrorField(BaseModel):
    """One offending input field."""

    loc: list[str | int]
    message: str


class ErrorBody(BaseModel):
    """The error itself."""

    code: str
    message: str
    fields: list[ErrorField] = []


class ErrorResponse(BaseModel):
    """Body of every non-2xx response."""

    error: ErrorBody


class ApiError(Exception):
    """Raise from a handler to answer with `status` and the error schema."""

    def __init__(self, status: int, code: str, message: str, fields: list[ErrorField] | None = None) -> None:
        super().__init__(message)
        self.status, self.code, self.message, self.fields = status, code, message, fields or []


def _body(code: str, message: str, fields: list[ErrorField] | None = None) -> dict[str, Any]:
    return ErrorResponse(error=ErrorBody(code=code, message=message, fields=fields or [])).model_dump()


def install_error_handlers(app: FastAPI) -> None:
    """Map ApiError, validation errors and HTTP errors onto the one error schema."""

    @app.exception_handler(ApiError)
    async def _api_error(_request: Request, exc: ApiError) -> JSONResponse:
        return JSONResponse(_body(exc.code, exc.message, exc.fields), status_code=exc.status)

    @app.exception_handler(RequestValidationError)
    async def _validation(_request: Request, exc: RequestValidationError) -> JSONResponse:
        fields = [ErrorField(loc=[str(p) if not isinstance(p, int) else p for p in err.get("loc", ())],
                             message=err.get("msg", "invalid")) for err in exc.errors()]
        return JSONResponse(_body("invalid_input", "Request input is invalid.", fields), status_code=422)

    @app.exception_handler(StarletteHTTPException)
    async def _http(_request: Request, exc: StarletteHTTPException) -> JSONResponse:
        code = {404: "not_found", 405: "method_not_allowed"}.get(exc.status_code, "http_error")
        return JSONResponse(_body(code, str(exc.detail)), status_code=exc.status_code,
                            headers=getattr(exc, "headers", None))
