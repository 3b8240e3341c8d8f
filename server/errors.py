"""The course server's domain errors, one tree. Each carries a stable ``code`` (what a client
switches on), a message a student or instructor can act on, an HTTP status, and an optional
``detail`` (JSON-able). The API turns every one into ``{"error": {"code", "message", "detail"}}``
in one place (``server.api.errors``); the command line prints the message.
"""

from __future__ import annotations

from typing import Any


class ShowlabError(Exception):
    """Base of every domain error."""

    code = "error"
    status = 400

    def __init__(self, message: str, detail: Any = None) -> None:
        super().__init__(message)
        self.message = message
        self.detail = detail


class ConfigError(ShowlabError):
    """A setting has a value the server cannot use."""

    code = "config_error"
    status = 500


class InvalidInput(ShowlabError):
    """The request's content is wrong (a bad formation, a bad roster row, ...)."""

    code = "invalid_input"
    status = 422


class NotAuthenticated(ShowlabError):
    """No valid session cookie or API token came with the request."""

    code = "not_authenticated"
    status = 401


class LoginFailed(ShowlabError):
    """Wrong username or password (the message never says which)."""

    code = "login_failed"
    status = 401


class CsrfFailed(ShowlabError):
    """A cookie-authenticated unsafe request came without the matching CSRF token."""

    code = "csrf_failed"
    status = 403


class Forbidden(ShowlabError):
    """The object is visible to the user but the action is not allowed for their role."""

    code = "forbidden"
    status = 403


class NotFound(ShowlabError):
    """No such object, or one the user may not see (the two look the same on purpose)."""

    code = "not_found"
    status = 404


class Conflict(ShowlabError):
    """The object already exists (a username, a course code, an enrolment)."""

    code = "conflict"
    status = 409


class TooLarge(ShowlabError):
    """The request body or a part of it exceeds a size limit."""

    code = "too_large"
    status = 413


class RateLimited(ShowlabError):
    """Too many attempts; ``retry_after_s`` says when to try again."""

    code = "rate_limited"
    status = 429

    def __init__(self, message: str, retry_after_s: int) -> None:
        super().__init__(message, {"retry_after_s": retry_after_s})
        self.retry_after_s = retry_after_s


class LimitReached(ShowlabError):
    """A quota is used up (the assignment's submission limit); ``detail`` says when it
    frees again, if ever."""

    code = "limit_reached"
    status = 429
