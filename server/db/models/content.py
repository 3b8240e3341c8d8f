"""What users make and keep: formations and shows, stored as the planner's JSON."""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import ForeignKey, String
from sqlalchemy.orm import Mapped, mapped_column

from server.db.base import Base, JSONDoc, UTCDateTime, utcnow


class Formation(Base):
    """A formation owned by a user: ``data`` is ``planner.io.formation_to_json_dict`` output
    (``"format": "showlab-formation"``), ``n_points`` its point count."""

    __tablename__ = "formations"

    id: Mapped[int] = mapped_column(primary_key=True)
    owner_id: Mapped[int] = mapped_column(ForeignKey("users.id", ondelete="CASCADE"), index=True)
    name: Mapped[str] = mapped_column(String(200))
    n_points: Mapped[int]
    data: Mapped[dict[str, Any]] = mapped_column(JSONDoc)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)


class Show(Base):
    """A show owned by a user: ``data`` is a planner plan JSON (``"format": "showlab-plan"``)
    or a recording's JSON, as ``kind`` says; ``n_drones`` its drone count."""

    __tablename__ = "shows"

    id: Mapped[int] = mapped_column(primary_key=True)
    owner_id: Mapped[int] = mapped_column(ForeignKey("users.id", ondelete="CASCADE"), index=True)
    name: Mapped[str] = mapped_column(String(200))
    kind: Mapped[str] = mapped_column(String(32))
    n_drones: Mapped[int]
    data: Mapped[dict[str, Any]] = mapped_column(JSONDoc)
    created_at: Mapped[datetime] = mapped_column(UTCDateTime, default=utcnow)
