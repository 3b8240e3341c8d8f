"""High-entropy secrets (session cookies, API tokens) and how they are stored.

A secret is 256 random bits, URL-safe, behind a readable prefix (``slt_`` for API tokens,
``sls_`` for sessions). Only its SHA-256 goes into the database: with that much entropy a
fast hash is right (nothing to brute-force; a slow one would only slow every request), and a
leaked table gives no usable credential.
"""

from __future__ import annotations

import hashlib
import secrets

TOKEN_PREFIX = "slt_"
SESSION_PREFIX = "sls_"
#: Characters of an API token kept in the clear to recognise it in a list (prefix + 4).
DISPLAY_PREFIX_LENGTH = len(TOKEN_PREFIX) + 4


def new_secret(prefix: str) -> str:
    """A new random secret: ``prefix`` + 43 URL-safe characters (256 bits)."""
    return prefix + secrets.token_urlsafe(32)


def hash_secret(secret: str) -> str:
    """The stored form of a secret: SHA-256, hex (64 characters)."""
    return hashlib.sha256(secret.encode()).hexdigest()
