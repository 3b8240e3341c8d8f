"""CSRF tokens for cookie-authenticated requests (the signed double-submit pattern).

The token is ``HMAC-SHA256(secret key, session secret)``: tied to one session, unforgeable
without the server's key, and checkable without storing anything. The server sends it in a
readable cookie and in the login response; a browser page echoes it in the ``X-CSRF-Token``
header of every unsafe request. A cross-site page can make the browser send the cookies but
cannot read them, so it cannot produce the header. Bearer-token requests carry no ambient
credential and need no CSRF token.
"""

from __future__ import annotations

import hashlib
import hmac


def csrf_token(secret_key: bytes, session_secret: str) -> str:
    return hmac.new(secret_key, b"csrf:" + session_secret.encode(), hashlib.sha256).hexdigest()


def csrf_valid(secret_key: bytes, session_secret: str, presented: str | None) -> bool:
    """True when ``presented`` is this session's token (compared in constant time)."""
    if not presented:
        return False
    return hmac.compare_digest(csrf_token(secret_key, session_secret), presented)
