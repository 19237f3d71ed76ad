"""Engines for the knowledge base. SQLite is the embedded default, set up for safe concurrent use.

Default location: ``$LIFELONG_DB`` if set, else ``./skills.db`` (the working directory's library). Any
SQLAlchemy URL is accepted; a bare path means a SQLite file.
"""

from __future__ import annotations

import os
from pathlib import Path

from sqlalchemy import Engine, create_engine, event, select
from sqlalchemy.orm import Session

from skills_db.errors import SchemaTooNew
from skills_db.models import Base, Meta

SCHEMA_VERSION = 1
DEFAULT_PATH = "skills.db"


def database_url(target: str | Path | None = None) -> str:
    """Turn a path, a URL or nothing (``$LIFELONG_DB``, then ``./skills.db``) into a SQLAlchemy URL."""
    target = str(target or os.environ.get("LIFELONG_DB") or DEFAULT_PATH)
    return target if "://" in target else f"sqlite:///{Path(target).expanduser()}"


def open_engine(target: str | Path | None = None) -> Engine:
    """Create an engine, create or check the schema, and return it.

    Raises:
        SchemaTooNew: the database was written by a newer lifelong (it is left untouched).
    """
    url = database_url(target)
    engine = create_engine(url, connect_args={"timeout": 30} if url.startswith("sqlite") else {})
    if url.startswith("sqlite"):
        _sqlite_safety(engine)
    with Session(engine) as session:
        Base.metadata.create_all(engine, tables=[Meta.__table__])
        row = session.scalar(select(Meta).where(Meta.key == "schema_version"))
        if row is not None and int(row.value) > SCHEMA_VERSION:
            raise SchemaTooNew(f"{url}: schema version {row.value} is newer than this lifelong's "
                               f"({SCHEMA_VERSION}); upgrade lifelong to open it")
    Base.metadata.create_all(engine)
    with Session(engine) as session, session.begin():
        if session.get(Meta, "schema_version") is None:
            session.add(Meta(key="schema_version", value=str(SCHEMA_VERSION)))
    return engine


def _sqlite_safety(engine: Engine) -> None:
    """WAL, a busy timeout, foreign keys on, and write transactions that take the write lock up front."""

    @event.listens_for(engine, "connect")
    def _on_connect(dbapi_conn, _record) -> None:
        dbapi_conn.isolation_level = None  # we issue BEGIN ourselves
        cur = dbapi_conn.cursor()
        cur.execute("PRAGMA journal_mode=WAL")
        cur.execute("PRAGMA busy_timeout=30000")
        cur.execute("PRAGMA foreign_keys=ON")
        cur.execute("PRAGMA synchronous=NORMAL")
        cur.close()

    @event.listens_for(engine, "begin")
    def _on_begin(conn) -> None:
        conn.exec_driver_sql("BEGIN IMMEDIATE")
