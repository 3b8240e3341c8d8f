"""Runs keep how the show met the assignment's target formation (``target``: the grader's
``TargetResult``; null for runs graded before, and for runs that failed).

Revision ID: 0005
Revises: 0004_pages11
Create Date: 2026-12-17 19:10:00
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op
from sqlalchemy.dialects import postgresql

revision: str = "0005"
down_revision: str | None = "0004_pages11"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("runs", schema=None) as batch_op:
        batch_op.add_column(sa.Column(
            "target", sa.JSON().with_variant(postgresql.JSONB(astext_type=sa.Text()),
                                             "postgresql"), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("runs", schema=None) as batch_op:
        batch_op.drop_column("target")
