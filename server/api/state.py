"""What every request shares: settings, the database engine and session factory, the
password hasher, the loaded assignment folders. ``open_state`` prepares it once per process:
data folder, database migrated to the newest revision, assignments loaded (a bad folder is
logged with its lines and skipped), the job queue attached (``SHOWLAB_QUEUE=procrastinate``),
demo data on a first embedded start."""

from __future__ import annotations

import logging
from dataclasses import dataclass

from argon2 import PasswordHasher
from sqlalchemy import Engine
from sqlalchemy.orm import Session, sessionmaker

from server.accounts.demo import DemoLogin, seed_demo
from server.accounts.passwords import make_hasher
from server.db.engine import make_engine, make_session_factory, transaction
from server.db.migrate import upgrade
from server.grading.loader import Catalogue, load_assignments
from server.settings import Settings

log = logging.getLogger("showlab.server")


@dataclass(frozen=True)
class ServerState:
    settings: Settings
    engine: Engine
    sessions: sessionmaker[Session]
    hasher: PasswordHasher
    #: The assignment folders of ``settings.assignments_dir`` that validated, by slug.
    catalogue: Catalogue


def load_catalogue(settings: Settings) -> Catalogue:
    """The assignment folders; each bad one is logged (every problem with its line)."""
    catalogue = load_assignments(settings.assignments_dir)
    for error in catalogue.errors:
        log.error("assignment skipped:\n%s", error)
    if not catalogue.assignments:
        log.warning("no assignment loaded from %s", settings.assignments_dir)
    return catalogue


def open_state(settings: Settings) -> tuple[ServerState, list[DemoLogin]]:
    """Create the data folder, upgrade the database, seed demo data when enabled and the
    database is empty; return the state and the demo logins made now ([] if none)."""
    settings.ensure_data_dir()
    _ = settings.secret  # create the key file now, not in the first request
    engine = make_engine(settings.database)
    upgrade(engine)
    state = ServerState(settings, engine, make_session_factory(engine), make_hasher(settings),
                        load_catalogue(settings))
    if settings.queue == "procrastinate":  # queued runs also become jobs (docs/workers.md)
        from server.grading.tasks import attach

        attach(settings, engine, state.sessions)
    logins: list[DemoLogin] = []
    if settings.demo_enabled:
        with transaction(state.sessions) as db:
            logins = seed_demo(db, state.hasher, state.catalogue)
    return state, logins
