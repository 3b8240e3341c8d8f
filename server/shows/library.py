"""The user's library: a formation or a builder show exists for its owner only (anyone else
gets NotFound, exactly as for an id that does not exist), and renaming a formation."""

from __future__ import annotations

from sqlalchemy.orm import Session as DbSession

from server.db.models import Formation, Show, User
from server.errors import InvalidInput, NotFound

#: ``shows.kind`` of the show builder's documents.
BUILDER = "builder"


def own_formation(db: DbSession, user: User, formation_id: int) -> Formation:
    row = db.get(Formation, formation_id)
    if row is None or row.owner_id != user.id:
        raise NotFound(f"no formation {formation_id}")
    return row


def own_show(db: DbSession, user: User, show_id: int) -> Show:
    row = db.get(Show, show_id)
    if row is None or row.owner_id != user.id or row.kind != BUILDER:
        raise NotFound(f"no show {show_id}")
    return row


def rename_formation(row: Formation, name: str) -> None:
    """Rename (the stored JSON's name too); InvalidInput for a blank name."""
    name = name.strip()
    if not name:
        raise InvalidInput("the formation's name must not be blank")
    if len(name) > 200:
        raise InvalidInput("a formation's name has at most 200 characters")
    row.name = name
    row.data = {**row.data, "name": name}
