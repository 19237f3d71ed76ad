"""Random baselines (``evaluate --random``, kept so that a skill's score can be normalized later) and experiment
results (an experiment's ``--json``, kept so that ``report --html`` can show it).

Revision ID: 0008
"""

import sqlalchemy as sa
from alembic import op

revision = "0008"
down_revision = "0007"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table("baselines",
                    sa.Column("id", sa.Integer, primary_key=True),
                    sa.Column("task", sa.String(64), nullable=False, index=True),
                    sa.Column("arena", sa.String(128), nullable=False),
                    sa.Column("trials", sa.Integer, nullable=False),
                    sa.Column("episodes", sa.Integer, nullable=False),
                    sa.Column("steps_per_episode", sa.Integer, nullable=False),
                    sa.Column("per_trial", sa.JSON, nullable=False),
                    sa.Column("mean", sa.Double, nullable=False),
                    sa.Column("std", sa.Double, nullable=False),
                    sa.Column("seeds", sa.JSON, nullable=False),
                    sa.Column("created_at", sa.DateTime, nullable=False))
    op.create_table("experiment_results",
                    sa.Column("id", sa.Integer, primary_key=True),
                    sa.Column("name", sa.String(200), nullable=False, unique=True),
                    sa.Column("experiment", sa.String(32), nullable=False),
                    sa.Column("result", sa.JSON, nullable=False),
                    sa.Column("created_at", sa.DateTime, nullable=False))


def downgrade() -> None:
    op.drop_table("experiment_results")
    op.drop_table("baselines")
