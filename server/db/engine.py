"""Database engines and sessions.

SQLite (the embedded default) gets, on every new connection: WAL journaling (readers never
block the writer, a committed transaction survives a killed process), ``synchronous=NORMAL``
(safe with WAL), foreign keys enforced, and a busy timeout so concurrent writers wait instead
of failing. PostgreSQL is used through psycopg 3 (``postgresql+psycopg://``).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from sqlalchemy import Engine, create_engine, event
from sqlalchemy.engine import make_url
from sqlalchemy.orm import Session, sessionmaker

from server.errors import ConfigError

#: How long a SQLite connection waits for another writer's lock, milliseconds.
SQLITE_BUSY_TIMEOUT_MS = 10_000


def _sqlite_pragmas(dbapi_connection: Any, _record: Any) -> None:
    cursor = dbapi_connection.cursor()
    try:
        cursor.execute("PRAGMA journal_mode=WAL")
        cursor.execute("PRAGMA synchronous=NORMAL")
        cursor.execute("PRAGMA foreign_keys=ON")
        cursor.execute(f"PRAGMA busy_timeout={SQLITE_BUSY_TIMEOUT_MS}")
    finally:
        cursor.close()


def make_engine(url: str) -> Engine:
    """An engine for ``url`` (``sqlite:///path`` or ``postgresql+psycopg://...``).

    A plain ``postgresql://`` URL is taken to mean psycopg 3. Any other driver is refused
    with a message naming the supported ones.
    """
    parsed = make_url(url)
    backend = parsed.get_backend_name()
    if backend == "sqlite":
        if parsed.database and parsed.database != ":memory:":
            Path(parsed.database).parent.mkdir(parents=True, exist_ok=True)
        engine = create_engine(parsed, connect_args={"check_same_thread": False})
        event.listen(engine, "connect", _sqlite_pragmas)
        return engine
    if backend == "postgresql":
        if parsed.drivername == "postgresql":
            parsed = parsed.set(drivername="postgresql+psycopg")
        if parsed.get_driver_name() != "psycopg":
            raise ConfigError(f"database URL driver {parsed.drivername!r} is not supported: "
                              "use postgresql+psycopg://user:password@host/dbname")
        return create_engine(parsed, pool_pre_ping=True)
    raise ConfigError(f"database URL {parsed.render_as_string(hide_password=True)!r}: "
                      "Showlab supports sqlite:///PATH and postgresql+psycopg://...")


def make_session_factory(engine: Engine) -> sessionmaker[Session]:
    """Sessions that keep loaded objects usable after commit (``expire_on_commit=False``)."""
    return sessionmaker(engine, expire_on_commit=False)


@contextmanager
def transaction(factory: sessionmaker[Session]) -> Iterator[Session]:
    """A session whose work is committed when the block ends normally and rolled back
    entirely when it raises, so a failure leaves no half record."""
    with factory() as session, session.begin():
        yield session
