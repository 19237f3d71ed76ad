"""Skills get a run tag, so experiments can resume by looking finished runs up; evaluations record the task
whose reward they measured.

Revision ID: 0002
"""

import sqlalchemy as sa
from alembic import op

revision = "0002"
down_revision = "0001"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("skills") as batch:
        batch.add_column(sa.Column("tag", sa.String(200), nullable=True))
        batch.create_index("ix_skills_tag", ["tag"])
    with op.batch_alter_table("evaluations") as batch:
        batch.add_column(sa.Column("task", sa.String(64), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("evaluations") as batch:
        batch.drop_column("task")
    with op.batch_alter_table("skills") as batch:
        batch.drop_index("ix_skills_tag")
        batch.drop_column("tag")
