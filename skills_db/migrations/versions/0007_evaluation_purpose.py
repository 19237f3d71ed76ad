"""An evaluation records what it was for: "test" (``lifelong evaluate``, an experiment's test phase) or "check"
(``solve`` checking a start against its target, on seeds of its own). Rows from before have none.

Revision ID: 0007
"""

import sqlalchemy as sa
from alembic import op

revision = "0007"
down_revision = "0006"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("evaluations") as batch:
        batch.add_column(sa.Column("purpose", sa.String(16), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("evaluations") as batch:
        batch.drop_column("purpose")
