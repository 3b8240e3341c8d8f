"""``POST /auth/login`` (username and password -> session cookie + CSRF token) and
``POST /auth/logout``.

Cookies: the session secret (HttpOnly, SameSite=Lax, Path=/, Secure per ``cookie_secure``)
and the CSRF token (readable by the page's script, same attributes otherwise). Login accepts
JSON only: a cross-site HTML form cannot send it, which with SameSite=Lax stops login CSRF.
"""

from __future__ import annotations

from fastapi import APIRouter, Request, Response, status

from server.accounts.csrf import csrf_token, csrf_valid
from server.accounts.passwords import needs_rehash, verify_password
from server.accounts.ratelimit import check_login_allowed, clear_account, record_failure
from server.accounts.sessions import create_session, end_session, session_user
from server.accounts.users import find_user
from server.api.deps import Db, State, client_address
from server.api.routes.me import me_out
from server.api.schemas import LoginIn, LoginOut
from server.api.state import ServerState
from server.errors import CsrfFailed, LoginFailed

router = APIRouter(prefix="/auth", tags=["auth"])


def _secure(state: ServerState, request: Request) -> bool:
    mode = state.settings.cookie_secure
    return mode == "always" or (mode == "auto" and request.url.scheme == "https")


def _set_cookies(response: Response, state: ServerState, request: Request, session: str,
                 csrf: str) -> None:
    s = state.settings
    common = {"max_age": s.session_lifetime_s, "path": "/", "samesite": "lax",
              "secure": _secure(state, request)}
    response.set_cookie(s.session_cookie, session, httponly=True, **common)
    response.set_cookie(s.csrf_cookie, csrf, httponly=False, **common)


@router.post("/login", response_model=LoginOut, responses={401: {}, 429: {}})
def login(body: LoginIn, request: Request, response: Response, state: State, db: Db) -> LoginOut:
    """Log in with a password. Wrong name or password both answer 401 ``login_failed``; too
    many failures for the account or the address answer 429 ``rate_limited``."""
    username = body.username.strip().lower()
    address = client_address(request)
    check_login_allowed(db, state.settings, username, address)
    user = find_user(db, username)
    ok = verify_password(state.hasher, user.password_hash if user else None, body.password)
    if user is None or not ok or not user.is_active:
        record_failure(db, state.settings, username, address)
        db.commit()  # the failure counts even though the request fails
        raise LoginFailed("wrong username or password")
    clear_account(db, username)
    assert user.password_hash is not None
    if needs_rehash(state.hasher, user.password_hash):
        user.password_hash = state.hasher.hash(body.password)
    old = request.cookies.get(state.settings.session_cookie)
    if old:
        end_session(db, old)
    secret, session = create_session(db, user, state.settings.session_lifetime_s, address=address,
                            user_agent=request.headers.get("user-agent"))
    csrf = csrf_token(state.settings.secret, secret)
    _set_cookies(response, state, request, secret, csrf)
    return LoginOut(user=me_out(db, user), csrf_token=csrf, expires_at=session.expires_at)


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
    response.delete_cookie(s.session_cookie, path="/")
    response.delete_cookie(s.csrf_cookie, path="/")
    return response
