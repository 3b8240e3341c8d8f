"""What every request shares: settings, the database engine and session factory, the
password hasher. ``open_state`` prepares it once per process: data folder, database
migrated to the newest revision, demo data on a first embedded start."""

from __future__ import annotations

from dataclasses import dataclass

from argon2 import PasswordHasher
from sqlalchemy import Engine
from sqlalchemy.orm import Session, sessionmaker

from server.accounts.demo import DemoLogin, seed_demo
from server.accounts.passwords import make_hasher
from server.db.engine import make_engine, make_session_factory, transaction
from server.db.migrate import upgrade
from server.settings import Settings


@dataclass(frozen=True)
class ServerState:
    settings: Settings
    engine: Engine
    sessions: sessionmaker[Session]
    hasher: PasswordHasher


def open_state(settings: Settings) -> tuple[ServerState, list[DemoLogin]]:
    """Create the data folder, upgrade the database, seed demo data when enabled and the
    database is empty; return the state and the demo logins made now ([] if none)."""
    settings.ensure_data_dir()
    _ = settings.secret  # create the key file now, not in the first request
    engine = make_engine(settings.database)
    upgrade(engine)
    state = ServerState(settings, engine, make_session_factory(engine), make_hasher(settings))
    logins: list[DemoLogin] = []
    if settings.demo_enabled:
        with transaction(state.sessions) as db:
            logins = seed_demo(db, state.hasher)
    return state, logins
