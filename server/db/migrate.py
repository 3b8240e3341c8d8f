"""Alembic, driven from code: the migration scripts live in ``server/db/migrations`` (shipped
with the package, no alembic.ini needed). The server upgrades its database to the newest
revision at start; ``alembic_config`` serves the tests and ``python -m server.db.migrate``
(``revision -m MESSAGE`` autogenerates the next numbered migration against a database
at the current head).
"""

from __future__ import annotations

import sys
from pathlib import Path

from alembic import command
from alembic.config import Config
from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory
from sqlalchemy import Engine, text

MIGRATIONS_DIR = Path(__file__).with_name("migrations")
#: Any fixed 64-bit key: PostgreSQL servers starting together upgrade one after the other.
_PG_MIGRATION_LOCK = 0x5E0B1A6


def alembic_config() -> Config:
    """An Alembic config for the package's migrations (env.py takes the connection from
    ``config.attributes["connection"]``)."""
    cfg = Config()
    cfg.set_main_option("script_location", str(MIGRATIONS_DIR))
    return cfg


def head_revision() -> str:
    """The newest migration's revision id."""
    head = ScriptDirectory.from_config(alembic_config()).get_current_head()
    assert head is not None
    return head


def current_revision(engine: Engine) -> str | None:
    """The revision the database is at (None for an empty database)."""
    with engine.connect() as conn:
        return MigrationContext.configure(conn).get_current_revision()


def upgrade(engine: Engine) -> None:
    """Bring the database to the newest revision, in one transaction (PostgreSQL also holds an
    advisory lock, so concurrent starts do not race); a no-op when it is already there."""
    cfg = alembic_config()
    with engine.begin() as conn:
        if conn.dialect.name == "postgresql":
            conn.execute(text("SELECT pg_advisory_xact_lock(:k)"), {"k": _PG_MIGRATION_LOCK})
        cfg.attributes["connection"] = conn
        command.upgrade(cfg, "head")


def main(argv: list[str]) -> int:
    """``python -m server.db.migrate revision -m MESSAGE [--url URL]``: autogenerate."""
    import argparse

    from server.db.engine import make_engine
    from server.settings import Settings

    parser = argparse.ArgumentParser(prog="python -m server.db.migrate")
    parser.add_argument("action", choices=["upgrade", "revision"])
    parser.add_argument("-m", "--message", default="change")
    parser.add_argument("--url", default=None)
    args = parser.parse_args(argv)
    engine = make_engine(args.url or Settings().database)
    if args.action == "upgrade":
        upgrade(engine)
        return 0
    upgrade(engine)
    with engine.begin() as conn:
        cfg = alembic_config()
        cfg.attributes["connection"] = conn
        rev_id = f"{int(head_revision()) + 1:04d}"
        command.revision(cfg, message=args.message, autogenerate=True, rev_id=rev_id)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
