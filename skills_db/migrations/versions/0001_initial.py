"""Initial schema: tasks, constituents, initializations, skills, lineage, runs, evaluations.

Revision ID: 0001
"""

import sqlalchemy as sa
from alembic import op

revision = "0001"
down_revision = None
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "tasks",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("name", sa.String(64), nullable=False, unique=True),
        sa.Column("kind", sa.String(16), nullable=False),
        sa.Column("description", sa.String, nullable=False),
        sa.Column("reward", sa.String, nullable=True),
        sa.Column("features", sa.JSON, nullable=False),
        sa.Column("scaffold_arena", sa.JSON, nullable=False),
        sa.Column("test_arena", sa.JSON, nullable=False),
        sa.Column("spec", sa.JSON, nullable=False),
        sa.Column("created_at", sa.DateTime, nullable=False))
    op.create_table(
        "task_constituents",
        sa.Column("task_id", sa.Integer, sa.ForeignKey("tasks.id", ondelete="CASCADE"), primary_key=True),
        sa.Column("constituent_id", sa.Integer, sa.ForeignKey("tasks.id", ondelete="RESTRICT"), primary_key=True))
    op.create_table(
        "initializations",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("features", sa.JSON, nullable=False),
        sa.Column("architecture", sa.JSON, nullable=False),
        sa.Column("seed", sa.Integer, nullable=False),
        sa.Column("actor_weights", sa.LargeBinary, nullable=False),
        sa.Column("critic_weights", sa.LargeBinary, nullable=False),
        sa.Column("sha256", sa.String(64), nullable=False, unique=True),
        sa.Column("created_at", sa.DateTime, nullable=False))
    op.create_table(
        "skills",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("task_id", sa.Integer, sa.ForeignKey("tasks.id", ondelete="RESTRICT"), nullable=False),
        sa.Column("version", sa.Integer, nullable=False),
        sa.Column("origin", sa.String(16), nullable=False),
        sa.Column("method", sa.String(32), nullable=True),
        sa.Column("coefficients", sa.JSON, nullable=True),
        sa.Column("representation", sa.Integer, nullable=False),
        sa.Column("features", sa.JSON, nullable=False),
        sa.Column("architecture", sa.JSON, nullable=False),
        sa.Column("hyperparameters", sa.JSON, nullable=False),
        sa.Column("seed", sa.Integer, nullable=True),
        sa.Column("arena", sa.String(128), nullable=False),
        sa.Column("actor_weights", sa.LargeBinary, nullable=False),
        sa.Column("actor_sha256", sa.String(64), nullable=False),
        sa.Column("critic_weights", sa.LargeBinary, nullable=False),
        sa.Column("critic_sha256", sa.String(64), nullable=False),
        sa.Column("init_id", sa.Integer, sa.ForeignKey("initializations.id", ondelete="RESTRICT"), nullable=True),
        sa.Column("status", sa.String(16), nullable=False),
        sa.Column("created_at", sa.DateTime, nullable=False),
        sa.UniqueConstraint("task_id", "version"))
    op.create_table(
        "skill_parents",
        sa.Column("skill_id", sa.Integer, sa.ForeignKey("skills.id", ondelete="CASCADE"), primary_key=True),
        sa.Column("parent_id", sa.Integer, sa.ForeignKey("skills.id", ondelete="RESTRICT"), primary_key=True),
        sa.Column("role", sa.String(16), nullable=False),
        sa.Column("position", sa.Integer, nullable=False))
    op.create_table(
        "runs",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("skill_id", sa.Integer, sa.ForeignKey("skills.id", ondelete="CASCADE"), nullable=False,
                  unique=True),
        sa.Column("episodes", sa.Integer, nullable=False),
        sa.Column("steps_per_episode", sa.Integer, nullable=False),
        sa.Column("episode_rewards", sa.JSON, nullable=False),
        sa.Column("steps", sa.Integer, nullable=False),
        sa.Column("wall_time", sa.Double, nullable=False),
        sa.Column("package_version", sa.String(32), nullable=False),
        sa.Column("machine", sa.String(128), nullable=False))
    op.create_table(
        "evaluations",
        sa.Column("id", sa.Integer, primary_key=True),
        sa.Column("skill_id", sa.Integer, sa.ForeignKey("skills.id", ondelete="CASCADE"), nullable=False),
        sa.Column("arena", sa.String(128), nullable=False),
        sa.Column("trials", sa.Integer, nullable=False),
        sa.Column("episodes", sa.Integer, nullable=False),
        sa.Column("steps_per_episode", sa.Integer, nullable=False),
        sa.Column("per_trial", sa.JSON, nullable=False),
        sa.Column("mean", sa.Double, nullable=False),
        sa.Column("std", sa.Double, nullable=False),
        sa.Column("seeds", sa.JSON, nullable=False),
        sa.Column("created_at", sa.DateTime, nullable=False))
    op.create_index("ix_evaluations_skill_id", "evaluations", ["skill_id"])


def downgrade() -> None:
    for table in ("evaluations", "runs", "skill_parents", "skills", "initializations", "task_constituents",
                  "tasks"):
        op.drop_table(table)
