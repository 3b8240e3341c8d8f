"""Flash messages: one line left for the next page a redirect leads to ("Submitted version
3", "Logged out"), carried in a short-lived cookie signed with the server's key (a page never
shows a message another site planted) and cleared by the page that shows it."""

from __future__ import annotations

import base64
import hashlib
import hmac
import json
from collections.abc import Callable

from fastapi import Request, Response

COOKIE = "showlab_flash"
KINDS = frozenset({"info", "success", "error"})
MAX_AGE_S = 60


def _key(request: Request) -> bytes:
    return request.app.state.showlab.settings.secret


def _sign(key: bytes, payload: bytes) -> str:
    return hmac.new(key, b"flash:" + payload, hashlib.sha256).hexdigest()


def flash(request: Request, response: Response, kind: str, text: str) -> None:
    """Leave ``text`` (``kind``: info, success or error) for the next page shown."""
    assert kind in KINDS, kind
    payload = base64.urlsafe_b64encode(json.dumps([kind, text[:500]]).encode())
    value = f"{payload.decode()}.{_sign(_key(request), payload)}"
    response.set_cookie(COOKIE, value, max_age=MAX_AGE_S, path="/", httponly=True,
                        samesite="lax")


def pop_flashes(request: Request) -> tuple[list[dict[str, str]],
                                           Callable[[Response], None] | None]:
    """The waiting message (none when absent or badly signed) and a function clearing it on
    the response that shows it (None when there is nothing to clear)."""
    raw = request.cookies.get(COOKIE)
    if not raw:
        return [], None
    payload, _, signature = raw.encode().partition(b".")

    def clear(response: Response) -> None:
        response.delete_cookie(COOKIE, path="/")

    if not hmac.compare_digest(_sign(_key(request), payload), signature.decode(errors="replace")):
        return [], clear
    try:
        kind, text = json.loads(base64.urlsafe_b64decode(payload))
    except ValueError:
        return [], clear
    return ([{"kind": kind, "text": text}] if kind in KINDS else []), clear
