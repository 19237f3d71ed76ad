"""A lease records its holder's process start time (a reused pid is not the holder) and when it was taken (what a
waiting coordinator says).

Revision ID: 0009
"""

import sqlalchemy as sa
from alembic import op

revision = "0009"
down_revision = "0008"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("leases") as batch:
        batch.add_column(sa.Column("started", sa.BigInteger, nullable=True))
        batch.add_column(sa.Column("taken_at", sa.Double, nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("leases") as batch:
        batch.drop_column("taken_at")
        batch.drop_column("started")
