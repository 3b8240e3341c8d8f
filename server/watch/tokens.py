"""Watch tokens: the signed, expiring part of a shareable watch link.

A token is ``<expiry>.<signature>``: the expiry as Unix seconds, and
``HMAC-SHA256(server secret, "watch:<session id>:<expiry>")`` in URL-safe base64. It opens
one session's view until it expires, for whoever holds it; it needs no storage, cannot be
moved to another session or given a later expiry without the server's key, and proves nothing
else (it is no login). Links cannot be revoked one by one; keep their lifetime short (the
default is :data:`DEFAULT_LIFETIME_S`).
"""

from __future__ import annotations

import base64
import hashlib
import hmac
import time

#: Lifetime of a watch link when the request names none, s (a lecture).
DEFAULT_LIFETIME_S = 4 * 3600
#: The longest lifetime a watch link may be given, s.
MAX_LIFETIME_S = 7 * 24 * 3600


def _signature(secret: bytes, session_id: str, expires_at: int) -> str:
    mac = hmac.new(secret, f"watch:{session_id}:{expires_at}".encode(), hashlib.sha256)
    return base64.urlsafe_b64encode(mac.digest()).rstrip(b"=").decode()


def watch_token(secret: bytes, session_id: str, expires_at: int) -> str:
    """The token that opens ``session_id``'s view until ``expires_at`` (Unix seconds)."""
    return f"{expires_at}.{_signature(secret, session_id, expires_at)}"


def token_expiry(secret: bytes, session_id: str, token: str | None,
                 now: float | None = None) -> int | None:
    """The expiry (Unix seconds) of a valid, unexpired token for ``session_id``; None for
    a missing, malformed, forged, other session's or expired one (compared in constant
    time)."""
    if not token:
        return None
    head, _, signature = token.partition(".")
    if not head.isdigit() or len(head) > 12:
        return None
    expires_at = int(head)
    if not hmac.compare_digest(_signature(secret, session_id, expires_at), signature):
        return None
    return expires_at if expires_at > (time.time() if now is None else now) else None
