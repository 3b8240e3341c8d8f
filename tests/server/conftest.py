"""Fixtures of the course server tests: a database of each kind (SQLite file, PostgreSQL),
fast password hashing, settings with a temporary data folder.

PostgreSQL comes from ``SHOWLAB_TEST_POSTGRES_URL`` (scripts/test.sh sets it up when run as
root with apt; CI does). Each test gets a database of its own, created and dropped here.
"""

from __future__ import annotations

import os
import secrets
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
from psycopg.errors import InsufficientPrivilege
from sqlalchemy import Engine, create_engine, text
from sqlalchemy.engine import make_url
from sqlalchemy.exc import ProgrammingError

from server.db.engine import make_engine
from server.settings import Settings

POSTGRES_URL = os.environ.get("SHOWLAB_TEST_POSTGRES_URL", "")
NO_POSTGRES = ("PostgreSQL tests need SHOWLAB_TEST_POSTGRES_URL (a role allowed to create "
               "databases); bash scripts/test.sh sets one up when run as root with apt")


@contextmanager
def fresh_postgres_database() -> Iterator[str]:
    """Create an empty PostgreSQL database, yield its URL, drop it (skip without one)."""
    if not POSTGRES_URL:
        pytest.skip(NO_POSTGRES)
    admin = create_engine(make_url(POSTGRES_URL).set(drivername="postgresql+psycopg"),
                          isolation_level="AUTOCOMMIT")
    name = f"showlab_t_{secrets.token_hex(6)}"
    with admin.connect() as conn:
        conn.execute(text(f'CREATE DATABASE "{name}"'))
    try:
        yield make_url(POSTGRES_URL).set(database=name).render_as_string(hide_password=False)
    finally:
        _drop_database(admin, name)
        admin.dispose()


def _drop_database(admin: Engine, name: str, attempts: int = 100) -> None:
    """``DROP DATABASE ... WITH (FORCE)``. An autovacuum worker on the database runs as the
    superuser, whose backend the test role may not terminate ("must be a member of the role
    whose process is being terminated"); it ends within moments, so try again meanwhile."""
    for attempt in range(attempts):
        try:
            with admin.connect() as conn:
                conn.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
            return
        except ProgrammingError as exc:
            if not isinstance(exc.orig, InsufficientPrivilege) or attempt == attempts - 1:
                raise
            time.sleep(0.05)


@pytest.fixture
def postgres_url() -> Iterator[str]:
    """The URL of a fresh, empty PostgreSQL database, dropped after the test."""
    with fresh_postgres_database() as url:
        yield url


@pytest.fixture(params=["sqlite", "postgresql"])
def database_url(request: pytest.FixtureRequest, tmp_path: Path) -> str:
    """An empty database of each kind: the SQLite file in a temporary folder, and PostgreSQL."""
    if request.param == "sqlite":
        return f"sqlite:///{tmp_path / 'db' / 'showlab.db'}"
    return request.getfixturevalue("postgres_url")


@pytest.fixture
def engine(database_url: str) -> Iterator[Engine]:
    eng = make_engine(database_url)
    yield eng
    eng.dispose()


def fast_settings(data_dir: Path, database_url: str = "", **overrides: object) -> Settings:
    """Settings for tests: a temporary data folder and cheap Argon2 parameters."""
    return Settings(data_dir=data_dir, database_url=database_url, argon2_time_cost=1,
                    argon2_memory_kib=64, argon2_parallelism=1, **overrides)


@pytest.fixture
def db_factory(engine: Engine):
    """A session factory on a freshly migrated database of each kind."""
    from server.db.engine import make_session_factory
    from server.db.migrate import upgrade

    upgrade(engine)
    return make_session_factory(engine)


@pytest.fixture
def hasher():
    from argon2 import PasswordHasher

    return PasswordHasher(time_cost=1, memory_cost=64, parallelism=1)
