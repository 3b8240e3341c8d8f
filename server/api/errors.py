"""The one place errors become HTTP answers: ``{"error": {"code", "message", "detail"}}``.

Domain errors (``server.errors``) keep their status and code; request validation errors are
422 ``invalid_request`` with pydantic's list in ``detail``; Starlette's own HTTP errors (unknown
route, wrong method) keep their status; a database constraint violation (two requests racing
to make the same unique thing) is 409 ``conflict``; anything else is a 500 ``internal_error``
that says nothing about the server's insides (the traceback goes to the log).
"""

from __future__ import annotations

import logging
from http import HTTPStatus
from typing import Any

from fastapi import FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from sqlalchemy.exc import IntegrityError
from starlette.exceptions import HTTPException as StarletteHTTPException

from server.errors import RateLimited, ShowlabError

log = logging.getLogger("showlab.api")


def error_response(status: int, code: str, message: str, detail: Any = None,
                   headers: dict[str, str] | None = None) -> JSONResponse:
    body = {"error": {"code": code, "message": message, "detail": jsonable_encoder(detail)}}
    return JSONResponse(body, status_code=status, headers=headers)


def _domain(_request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, ShowlabError)
    headers = {"Retry-After": str(exc.retry_after_s)} if isinstance(exc, RateLimited) else None
    return error_response(exc.status, exc.code, exc.message, exc.detail, headers)


def _validation(_request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RequestValidationError)
    errors = [{k: v for k, v in e.items() if k in ("loc", "msg", "type")} for e in exc.errors()]
    first = errors[0] if errors else {"loc": (), "msg": "invalid request"}
    where = ".".join(str(p) for p in first["loc"])
    return error_response(422, "invalid_request", f"{where}: {first['msg']}", errors)


def _http(_request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, StarletteHTTPException)
    phrase = HTTPStatus(exc.status_code).phrase
    code = phrase.lower().replace(" ", "_").replace("-", "_")
    message = exc.detail if isinstance(exc.detail, str) else phrase
    return error_response(exc.status_code, code, message, None, exc.headers)


def _integrity(request: Request, exc: Exception) -> JSONResponse:
    log.info("constraint violation on %s %s: %s", request.method, request.url.path, exc)
    return error_response(409, "conflict", "the change conflicts with the stored data (another "
                          "request may have made the same thing just now); reload and retry")


def _internal(request: Request, exc: Exception) -> JSONResponse:
    log.error("unhandled error on %s %s", request.method, request.url.path, exc_info=exc)
    return error_response(500, "internal_error",
                          "the server failed on this request; the error is in its log")


def install_error_handlers(app: FastAPI) -> None:
    app.add_exception_handler(ShowlabError, _domain)
    app.add_exception_handler(RequestValidationError, _validation)
    app.add_exception_handler(StarletteHTTPException, _http)
    app.add_exception_handler(IntegrityError, _integrity)
    app.add_exception_handler(Exception, _internal)
