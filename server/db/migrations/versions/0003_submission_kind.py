"""Submissions get a kind: ``graded`` (every existing one) or ``live`` (a kept live session,
practice only).

Revision ID: 0003
Revises: 0002
Create Date: 2026-12-17 07:40:00
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0003"
down_revision: str | None = "0002"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("submissions", schema=None) as batch_op:
        batch_op.add_column(sa.Column(
            "kind", sa.Enum("graded", "live", name="submission_kind", native_enum=False,
                            create_constraint=True, length=16),
            server_default="graded", nullable=False))


def downgrade() -> None:
    with op.batch_alter_table("submissions", schema=None) as batch_op:
        batch_op.drop_column("kind")
