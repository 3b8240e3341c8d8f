"""Who is looking at a page, and the CSRF check of the pages' form posts.

A page reads the browser session cookie of the API (``server.accounts.sessions``); there are
no API tokens on pages. :func:`page_context` puts a :class:`PageContext` on
``request.state.page`` (the layout reads it); :data:`PageUser` sends a guest to the login page
(:class:`LoginRequired`, turned into a redirect by :mod:`server.pages.errors`).

Form posts carry the CSRF token in a hidden ``csrf_token`` field: the session's token
(``server.accounts.csrf``, the same one the API takes in its header). The login form, before
any session, uses a signed double submit: ``GET /login`` sets a random nonce in an HttpOnly
cookie and puts ``HMAC(key, nonce)`` in the form, so another site can neither read nor make
a matching pair.
"""

from __future__ import annotations

import hashlib
import hmac
import secrets
from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, Request, Response
from starlette.datastructures import FormData

from server.accounts.csrf import csrf_token, csrf_valid
from server.accounts.sessions import session_user
from server.api.deps import Db, State
from server.api.state import ServerState
from server.db.models import User
from server.errors import CsrfFailed

LOGIN_NONCE_COOKIE = "showlab_login"
CSRF_FIELD = "csrf_token"
CSRF_REFUSED = ("the form had expired or came from another site; it was not sent. "
                "Reload the page and try again")


class LoginRequired(Exception):
    """A guest asked for a page that needs a login; ``next_path`` is where to return."""

    def __init__(self, next_path: str) -> None:
        super().__init__(next_path)
        self.next_path = next_path


@dataclass(frozen=True)
class PageContext:
    user: User | None
    #: The session's form token (None for a guest).
    csrf: str | None


def context_of(state: ServerState, db, request: Request) -> PageContext:  # noqa: ANN001
    """The viewer of ``request`` from its session cookie (a guest without a live one)."""
    secret = request.cookies.get(state.settings.session_cookie)
    user = session_user(db, secret) if secret else None
    if user is None or secret is None:
        return PageContext(None, None)
    return PageContext(user, csrf_token(state.settings.secret, secret))


def page_context(request: Request, state: State, db: Db) -> PageContext:
    page = context_of(state, db, request)
    request.state.page = page
    return page


def page_user(request: Request, page: Annotated[PageContext, Depends(page_context)]) -> User:
    if page.user is None:
        target = request.url.path + (f"?{request.url.query}" if request.url.query else "")
        raise LoginRequired(target)
    return page.user


Page = Annotated[PageContext, Depends(page_context)]
PageUser = Annotated[User, Depends(page_user)]


async def checked_form(request: Request, state: State, user: PageUser) -> FormData:
    """The posted form of a logged-in user, after its CSRF field matched the session."""
    form = await request.form()
    secret = request.cookies.get(state.settings.session_cookie, "")
    field = form.get(CSRF_FIELD)
    if not csrf_valid(state.settings.secret, secret, field if isinstance(field, str) else None):
        raise CsrfFailed(CSRF_REFUSED)
    return form


CheckedForm = Annotated[FormData, Depends(checked_form)]


def _login_token(key: bytes, nonce: str) -> str:
    return hmac.new(key, b"login-form:" + nonce.encode(), hashlib.sha256).hexdigest()


def issue_login_token(state: ServerState, request: Request) -> tuple[str, str]:
    """The nonce for the login cookie (the browser's, if it has one) and the form's token."""
    nonce = request.cookies.get(LOGIN_NONCE_COOKIE) or secrets.token_urlsafe(24)
    return nonce, _login_token(state.settings.secret, nonce)


def set_login_nonce(response: Response, nonce: str) -> None:
    response.set_cookie(LOGIN_NONCE_COOKIE, nonce, max_age=3600, path="/login",
                        httponly=True, samesite="lax")


def login_token_valid(state: ServerState, request: Request, presented: object) -> bool:
    nonce = request.cookies.get(LOGIN_NONCE_COOKIE)
    if not nonce or not isinstance(presented, str):
        return False
    return hmac.compare_digest(_login_token(state.settings.secret, nonce), presented)
