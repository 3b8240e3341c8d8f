"""Alembic environment: runs the migrations on the connection ``server.db.migrate`` hands in
(``config.attributes["connection"]``), in batch mode so ALTERs work on SQLite too."""

from __future__ import annotations

from alembic import context

import server.db.models  # noqa: F401  (registers every table)
from server.db.base import Base

config = context.config
connection = config.attributes.get("connection")
if connection is None:
    raise RuntimeError("run migrations through server.db.migrate (it passes the connection)")
context.configure(connection=connection, target_metadata=Base.metadata,
                  render_as_batch=True, compare_type=True)
with context.begin_transaction():
    context.run_migrations()
