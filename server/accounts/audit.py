"""Writing the audit log of instructor and admin actions (in the caller's transaction, so an
action and its audit entry are committed or rolled back together)."""

from __future__ import annotations

from typing import Any

from sqlalchemy.orm import Session as DbSession

from server.db.models import AuditEntry, User

#: The actor name of actions taken with ``showlab admin`` on the server machine.
CLI_ACTOR = "cli"


def record(db: DbSession, actor: User | None, action: str, *, target_type: str = "",
           target_id: int | None = None, course_id: int | None = None,
           **detail: Any) -> AuditEntry:
    """Add an audit entry: ``actor`` None means the command line (``showlab admin``)."""
    entry = AuditEntry(actor_id=actor.id if actor else None,
                       actor=actor.username if actor else CLI_ACTOR, action=action,
                       target_type=target_type, target_id=target_id, course_id=course_id,
                       detail=detail)
    db.add(entry)
    return entry
