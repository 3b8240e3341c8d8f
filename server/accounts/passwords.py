"""Password hashing with Argon2id (argon2-cffi), parameters from the settings.

Hashes are PHC strings (they carry their own parameters), so raising the cost later only
needs :func:`needs_rehash` at the next login.
"""

from __future__ import annotations

from argon2 import PasswordHasher
from argon2.exceptions import InvalidHashError, VerificationError

from server.errors import InvalidInput
from server.settings import Settings

#: Shortest password accepted, characters (NIST SP 800-63B's floor).
MIN_PASSWORD_LENGTH = 8
#: Longest accepted, characters (bounds the hashing work one request can ask for).
MAX_PASSWORD_LENGTH = 1024


def make_hasher(settings: Settings) -> PasswordHasher:
    return PasswordHasher(time_cost=settings.argon2_time_cost,
                          memory_cost=settings.argon2_memory_kib,
                          parallelism=settings.argon2_parallelism)


def check_password_policy(password: str) -> None:
    """Raise InvalidInput when ``password`` is too short or too long."""
    if len(password) < MIN_PASSWORD_LENGTH:
        raise InvalidInput(f"the password must have at least {MIN_PASSWORD_LENGTH} characters")
    if len(password) > MAX_PASSWORD_LENGTH:
        raise InvalidInput(f"the password must have at most {MAX_PASSWORD_LENGTH} characters")


def hash_password(hasher: PasswordHasher, password: str) -> str:
    check_password_policy(password)
    return hasher.hash(password)


def verify_password(hasher: PasswordHasher, stored_hash: str | None, password: str) -> bool:
    """True when ``password`` matches. With no stored hash (or a damaged one) a dummy hash is
    verified instead, so a missing account costs the same time as a wrong password."""
    if len(password) > MAX_PASSWORD_LENGTH:
        return False
    target = stored_hash or _dummy_hash(hasher)
    try:
        return hasher.verify(target, password) and stored_hash is not None
    except (VerificationError, InvalidHashError):
        return False


def needs_rehash(hasher: PasswordHasher, stored_hash: str) -> bool:
    return hasher.check_needs_rehash(stored_hash)


_DUMMY: dict[tuple[int, int, int], str] = {}


def _dummy_hash(hasher: PasswordHasher) -> str:
    key = (hasher.time_cost, hasher.memory_cost, hasher.parallelism)
    if key not in _DUMMY:
        _DUMMY[key] = hasher.hash("showlab-no-such-account")
    return _DUMMY[key]
