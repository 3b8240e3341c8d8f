"""``POST /auth/login`` (username and password -> session cookie + CSRF token) and
``POST /auth/logout``.

Cookies: the session secret (HttpOnly, SameSite=Lax, Path=/, Secure per ``cookie_secure``)
and the CSRF token (readable by the page's script, same attributes otherwise). Login accepts
JSON only: a cross-site HTML form cannot send it, which with SameSite=Lax stops login CSRF.
"""

from __future__ import annotations

from fastapi import APIRouter, Request, Response, status

from server.accounts.csrf import csrf_valid
from server.accounts.login import log_in
from server.accounts.sessions import end_session, session_user
from server.api.cookies import clear_session_cookies, set_session_cookies
from server.api.deps import Db, State, client_address
from server.api.routes.me import me_out
from server.api.schemas import LoginIn, LoginOut
from server.errors import CsrfFailed

router = APIRouter(prefix="/auth", tags=["auth"])


@router.post("/login", response_model=LoginOut, responses={401: {}, 429: {}})
def login(body: LoginIn, request: Request, response: Response, state: State, db: Db) -> LoginOut:
    """Log in with a password. Wrong name or password both answer 401 ``login_failed``; too
    many failures for the account or the address answer 429 ``rate_limited``."""
    s = state.settings
    done = log_in(db, s, state.hasher, body.username, body.password,
                  address=client_address(request), user_agent=request.headers.get("user-agent"),
                  old_secret=request.cookies.get(s.session_cookie))
    set_session_cookies(response, s, request, done.secret, done.csrf)
    return LoginOut(user=me_out(db, done.user), csrf_token=done.csrf,
                    expires_at=done.session.expires_at)


@router.post("/logout", status_code=status.HTTP_204_NO_CONTENT, responses={403: {}})
def logout(request: Request, state: State, db: Db) -> Response:
    """End the browser session (with its CSRF token) and clear the cookies. Without a live
    session there is nothing to end and the cookies are cleared all the same."""
    s = state.settings
    secret = request.cookies.get(s.session_cookie)
    if secret and session_user(db, secret) is not None:
        if not csrf_valid(s.secret, secret, request.headers.get(s.csrf_header)):
            raise CsrfFailed(f"send the {s.csrf_header} header to log out")
        end_session(db, secret)
    response = Response(status_code=status.HTTP_204_NO_CONTENT)
    clear_session_cookies(response, s)
    return response
