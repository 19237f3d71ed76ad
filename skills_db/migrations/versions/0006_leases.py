"""Leases: a coordinator that trains a run holds a row named by the run's identity, so that a second
coordinator of the same run on the same knowledge base waits for its result instead of training it again.

Revision ID: 0006
"""

import sqlalchemy as sa
from alembic import op

revision = "0006"
down_revision = "0005"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table("leases",
                    sa.Column("key", sa.String(64), primary_key=True),
                    sa.Column("host", sa.String(255), nullable=False),
                    sa.Column("pid", sa.Integer, nullable=False),
                    sa.Column("renewed_at", sa.Double, nullable=False))


def downgrade() -> None:
    op.drop_table("leases")
