"""The browser session's cookies, set at login and cleared at logout (the API's and the
pages' alike): the session secret (HttpOnly, SameSite=Lax, Path=/, Secure per
``cookie_secure``) and the CSRF token (readable by the page's script, same attributes
otherwise)."""

from __future__ import annotations

from fastapi import Request, Response

from server.settings import Settings


def secure_cookies(settings: Settings, request: Request) -> bool:
    mode = settings.cookie_secure
    return mode == "always" or (mode == "auto" and request.url.scheme == "https")


def set_session_cookies(response: Response, settings: Settings, request: Request, session: str,
                        csrf: str) -> None:
    common = {"max_age": settings.session_lifetime_s, "path": "/", "samesite": "lax",
              "secure": secure_cookies(settings, request)}
    response.set_cookie(settings.session_cookie, session, httponly=True, **common)
    response.set_cookie(settings.csrf_cookie, csrf, httponly=False, **common)


def clear_session_cookies(response: Response, settings: Settings) -> None:
    response.delete_cookie(settings.session_cookie, path="/")
    response.delete_cookie(settings.csrf_cookie, path="/")
