"""Alembic environment: migrations run on the connection :func:`lifelong.skills_db.database.open_engine` hands in."""

from alembic import context
from lifelong.skills_db.models import Base

connection = context.config.attributes["connection"]
context.configure(connection=connection, target_metadata=Base.metadata, render_as_batch=True)
with context.begin_transaction():
    context.run_migrations()
