"""The Alembic migrations and the models agree, on SQLite and PostgreSQL; SQLite connections
get WAL and foreign keys."""

from __future__ import annotations

import pytest
from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from sqlalchemy import Column, Engine, MetaData, String, text
from sqlalchemy.exc import IntegrityError

from server.db.base import Base
from server.db.migrate import current_revision, head_revision, upgrade


def test_migrations_create_exactly_the_models(engine: Engine) -> None:
    assert current_revision(engine) is None
    upgrade(engine)
    assert current_revision(engine) == head_revision()
    with engine.connect() as conn:
        ctx = MigrationContext.configure(conn, opts={"compare_type": True})
        diff = compare_metadata(ctx, Base.metadata)
    assert diff == []


def test_upgrade_twice_is_a_no_op(engine: Engine) -> None:
    upgrade(engine)
    upgrade(engine)
    assert current_revision(engine) == head_revision()


def test_a_model_change_without_migration_is_caught(engine: Engine) -> None:
    """The comparison above can fail: a column the migrations lack shows as a diff."""
    upgrade(engine)
    changed = MetaData(naming_convention=Base.metadata.naming_convention)
    for table in Base.metadata.sorted_tables:
        table.to_metadata(changed)
    changed.tables["users"].append_column(Column("nickname", String(20)))
    with engine.connect() as conn:
        diff = compare_metadata(MigrationContext.configure(conn), changed)
    assert [(d[0], d[3].name) for d in diff] == [("add_column", "nickname")]


def test_foreign_keys_are_enforced(engine: Engine) -> None:
    upgrade(engine)
    with pytest.raises(IntegrityError), engine.begin() as conn:
        conn.execute(text("INSERT INTO enrolments (course_id, user_id, role, section, created_at)"
                          " VALUES (999, 999, 'student', '', '2026-01-01 00:00:00')"))


def test_sqlite_runs_in_wal_mode(tmp_path) -> None:
    from server.db.engine import make_engine

    eng = make_engine(f"sqlite:///{tmp_path / 'x.db'}")
    with eng.connect() as conn:
        assert conn.execute(text("PRAGMA journal_mode")).scalar() == "wal"
        assert conn.execute(text("PRAGMA foreign_keys")).scalar() == 1
    eng.dispose()


def test_ids_are_never_reused(db_factory, hasher) -> None:
    """A deleted row's id does not come back (SQLite would reuse the highest id without
    AUTOINCREMENT; artefacts and audit entries name objects by id)."""
    from server.accounts.users import create_user
    from server.db.engine import transaction

    with transaction(db_factory) as db:
        first = create_user(db, hasher, "first")
        second = create_user(db, hasher, "second")
        old = second.id
        db.delete(second)
    with transaction(db_factory) as db:
        assert create_user(db, hasher, "third").id > old > first.id
