"""assignments: score_policy (which finished submission the gradebook counts: best or latest)

Revision ID: 0002
Revises: 0001
Create Date: 2026-12-17 07:31:52.711804
"""

from __future__ import annotations

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = '0002'
down_revision: str | None = '0001'
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    """Every existing assignment counts the best submission, as the gradebook did."""
    with op.batch_alter_table('assignments', schema=None) as batch_op:
        batch_op.add_column(sa.Column(
            'score_policy', sa.Enum('best', 'latest', name='score_policy', native_enum=False,
                                    create_constraint=True, length=16),
            server_default='best', nullable=False))


def downgrade() -> None:
    with op.batch_alter_table('assignments', schema=None) as batch_op:
        batch_op.drop_column('score_policy')
