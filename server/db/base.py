"""The declarative base shared by every model, and the column types both databases agree on.

Constraint names follow one convention, so Alembic migrations name them the same way on SQLite
and PostgreSQL. Timestamps are stored as UTC without a zone (SQLite keeps none) and come back
as timezone-aware UTC datetimes.
"""

from __future__ import annotations

import enum
from datetime import UTC, datetime
from typing import Any

from sqlalchemy import JSON, DateTime, Enum, MetaData, TypeDecorator
from sqlalchemy.dialects.postgresql import JSONB
from sqlalchemy.orm import DeclarativeBase, declared_attr

NAMING_CONVENTION = {
    "ix": "ix_%(column_0_label)s",
    "uq": "uq_%(table_name)s_%(column_0_N_name)s",
    "ck": "ck_%(table_name)s_%(constraint_name)s",
    "fk": "fk_%(table_name)s_%(column_0_name)s_%(referred_table_name)s",
    "pk": "pk_%(table_name)s",
}


def utcnow() -> datetime:
    """The current time, timezone-aware UTC (what every timestamp column holds)."""
    return datetime.now(UTC)


class UTCDateTime(TypeDecorator[datetime]):
    """A timestamp stored as naive UTC and read back as aware UTC; naive input is refused."""

    impl = DateTime(timezone=False)
    cache_ok = True

    def process_bind_param(self, value: datetime | None, dialect: Any) -> datetime | None:
        if value is None:
            return None
        if value.tzinfo is None:
            raise ValueError("timestamps must be timezone-aware (use server.db.base.utcnow())")
        return value.astimezone(UTC).replace(tzinfo=None)

    def process_result_value(self, value: datetime | None, dialect: Any) -> datetime | None:
        return None if value is None else value.replace(tzinfo=UTC)


#: JSON documents (planner JSON, reports, rubric results): JSONB on PostgreSQL.
JSONDoc = JSON().with_variant(JSONB(), "postgresql")


def str_enum(cls: type[enum.Enum], name: str) -> Enum:
    """A string column holding ``cls``'s values, checked by a named CHECK constraint (no
    native enum type, so adding a value later is a plain migration on both databases)."""
    return Enum(cls, name=name, native_enum=False, create_constraint=True,
                values_callable=lambda c: [m.value for m in c], length=16,
                validate_strings=True)


#: Ids are never reused, also on SQLite (AUTOINCREMENT): a deleted run's id must not come back
#: as another run (artefact folders and audit entries name objects by id).
NEVER_REUSE_IDS = {"sqlite_autoincrement": True}


def table_args(*items: Any) -> tuple[Any, ...]:
    """``__table_args__`` of a table with its own constraints or indexes (keeps
    :data:`NEVER_REUSE_IDS`)."""
    return (*items, NEVER_REUSE_IDS)


class Base(DeclarativeBase):
    """Base of every Showlab table."""

    metadata = MetaData(naming_convention=NAMING_CONVENTION)

    @declared_attr.directive
    def __table_args__(cls) -> Any:
        return NEVER_REUSE_IDS
