"""Evaluations record how their actions were drawn, so an experiment reuses only evaluations drawn the way it
would draw them now (rows from before have none and are measured again when asked for).

Revision ID: 0003
"""

import sqlalchemy as sa
from alembic import op

revision = "0003"
down_revision = "0002"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("evaluations") as batch:
        batch.add_column(sa.Column("draws", sa.String(32), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("evaluations") as batch:
        batch.drop_column("draws")
