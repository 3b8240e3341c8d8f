"""``/`` (guest: to the login page; user: to the dashboard), ``GET|POST /login`` and
``POST /logout``.

The login form posts username and password with its login token (the signed double submit of
:mod:`server.pages.session`); the password check, the rate limit and the session are the
API's (:func:`server.accounts.login.log_in`), the cookies the same (:mod:`server.api.cookies`).
"""

from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import RedirectResponse, Response

from server.accounts.login import log_in
from server.accounts.sessions import end_session
from server.api.cookies import clear_session_cookies, set_session_cookies
from server.api.deps import Db, State, client_address
from server.errors import LoginFailed, RateLimited
from server.pages.flash import flash
from server.pages.forms import FormErrors, text_field
from server.pages.session import (
    LOGIN_NONCE_COOKIE,
    CheckedForm,
    Page,
    PageUser,
    issue_login_token,
    login_token_valid,
    set_login_nonce,
)
from server.pages.templating import render

router = APIRouter()
HOME = "/dashboard"


def safe_next(value: object) -> str:
    """Where to go after login: a path on this site, else the dashboard (never another host:
    ``//evil`` and ``/\\evil`` are refused)."""
    if isinstance(value, str) and value.startswith("/") and not value.startswith(("//", "/\\")):
        return value
    return HOME


@router.get("/")
def home(page: Page) -> RedirectResponse:
    return RedirectResponse(HOME if page.user else "/login", status_code=303)


def login_form(request: Request, state, *, status: int = 200, username: str = "",  # noqa: ANN001
               next_path: str = HOME, errors: FormErrors | None = None) -> Response:
    nonce, token = issue_login_token(state, request)
    response = render(request, "login.html", status=status, nav="login", login_token=token,
                      username=username, next_path=next_path, errors=errors or FormErrors())
    set_login_nonce(response, nonce)
    return response


@router.get("/login")
def login_page(request: Request, state: State, page: Page) -> Response:
    next_path = safe_next(request.query_params.get("next"))
    if page.user is not None:
        return RedirectResponse(next_path, status_code=303)
    return login_form(request, state, next_path=next_path)


@router.post("/login")
async def login_post(request: Request, state: State) -> Response:
    form = await request.form()
    errors = FormErrors()
    username = text_field(form, "username", errors, "enter your username", max_length=64)
    password = text_field(form, "password", errors, "enter your password", max_length=1024,
                          strip=False)
    next_path = safe_next(form.get("next"))
    if not login_token_valid(state, request, form.get("login_token")):
        errors.add(None, "the login form had expired; it is fresh now, log in again")
        return login_form(request, state, status=403, username=username, next_path=next_path,
                          errors=errors)
    if errors:
        return login_form(request, state, status=422, username=username,
                          next_path=next_path, errors=errors)
    s = state.settings
    try:
        with state.sessions() as db, db.begin():
            done = log_in(db, s, state.hasher, username, password,
                          address=client_address(request),
                          user_agent=request.headers.get("user-agent"),
                          old_secret=request.cookies.get(s.session_cookie))
    except (LoginFailed, RateLimited) as exc:
        errors.add(None, exc.message)
        return login_form(request, state, status=exc.status, username=username,
                          next_path=next_path, errors=errors)
    response = RedirectResponse(next_path, status_code=303)
    set_session_cookies(response, s, request, done.secret, done.csrf)
    response.delete_cookie(LOGIN_NONCE_COOKIE, path="/login")
    return response


@router.post("/logout")
def logout(request: Request, state: State, db: Db, user: PageUser,
           form: CheckedForm) -> Response:
    end_session(db, request.cookies.get(state.settings.session_cookie, ""))
    response = RedirectResponse("/login", status_code=303)
    clear_session_cookies(response, state.settings)
    flash(request, response, "info", f"You are logged out, {user.display_name or user.username}.")
    return response
