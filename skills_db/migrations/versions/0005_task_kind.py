"""A compound records its measured kind (complementary, contradictory or disjoint, with the shares behind it) once
``lifelong diagnose`` has measured it (rows from before, and primitives, have none).

Revision ID: 0005
"""

import sqlalchemy as sa
from alembic import op

revision = "0005"
down_revision = "0004"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("tasks") as batch:
        batch.add_column(sa.Column("measured_kind", sa.JSON, nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("tasks") as batch:
        batch.drop_column("measured_kind")
