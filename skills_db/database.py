"""Engines for the knowledge base. SQLite is the embedded default, set up for safe concurrent use.

Default location: ``$LIFELONG_DB`` if set, else ``./skills.db`` (the working directory's library). Any
SQLAlchemy URL is accepted; a bare path means a SQLite file. The schema is versioned by Alembic migrations
(``skills_db/migrations``), applied when a database is opened.
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import TYPE_CHECKING

from lifelong.skills_db.errors import SchemaTooNew
from sqlalchemy import Engine, create_engine, event, inspect, text
from sqlalchemy.engine import make_url
from sqlalchemy.exc import ArgumentError

if TYPE_CHECKING:
    from alembic.config import Config

DEFAULT_PATH = "skills.db"
_MIGRATIONS = Path(__file__).with_name("migrations")
_MIGRATION_LOCK = 7_311_004
"""A PostgreSQL advisory lock key held while a process migrates the schema."""


def database_url(target: str | Path | None = None) -> str:
    """Turn a path, a URL or nothing (``$LIFELONG_DB``, then ``./skills.db``) into a SQLAlchemy URL."""
    target = str(target or os.environ.get("LIFELONG_DB") or DEFAULT_PATH)
    return target if "://" in target else f"sqlite:///{Path(target).expanduser()}"


def shown_url(target: str | Path | None = None) -> str:
    """:func:`database_url` as messages show it: a password in it replaced by ``***`` (it would end up in logs)."""
    url = database_url(target)
    try:
        return make_url(url).render_as_string(hide_password=True)
    except ArgumentError:  # not a URL SQLAlchemy can parse: the message says so
        return url


def _alembic_config() -> Config:
    from alembic.config import Config

    cfg = Config()
    cfg.set_main_option("script_location", str(_MIGRATIONS))
    return cfg


def known_revisions() -> list[str]:
    """The schema revisions this code knows, oldest first, read from the migration files' ``revision = "..."``
    lines: opening an up-to-date knowledge base needs no more (alembic, 0.2 s to import, loads only to migrate;
    tests/skills_db/test_repository.py holds this to alembic's own reading)."""
    found = []
    for path in sorted((_MIGRATIONS / "versions").glob("[0-9]*.py")):
        match = re.search(r'^revision = "([^"]+)"', path.read_text(), re.M)
        if match:
            found.append(match.group(1))
    return found


def schema_head() -> str:
    """The newest schema revision this code knows."""
    return known_revisions()[-1]


def _current_revision(conn) -> str | None:
    """The revision alembic stamped into the database, or None for one it never migrated."""
    if not inspect(conn).has_table("alembic_version"):
        return None
    return conn.execute(text("SELECT version_num FROM alembic_version")).scalar()


def open_engine(target: str | Path | None = None) -> Engine:
    """Create an engine and bring the schema up to date.

    Raises:
        SchemaTooNew: the database was written by a newer lifelong (it is left untouched).
    """
    url = database_url(target)
    engine = create_engine(url, connect_args={"timeout": 30} if url.startswith("sqlite") else {})
    known = set(known_revisions())
    # read the revision on a plain connection first: a database that is refused (newer schema, not a database
    # at all) is left byte-identical, where the WAL pragma of every later connection would rewrite its header
    with engine.connect() as conn:
        current = _current_revision(conn)
    engine.dispose()
    if current is not None and current not in known:
        raise SchemaTooNew(f"{url}: schema revision {current} is newer than this lifelong knows "
                           f"(head {schema_head()}); upgrade lifelong to open it")
    if url.startswith("sqlite"):
        _sqlite_safety(engine)
    if current != schema_head():
        from alembic import command

        cfg = _alembic_config()
        with engine.begin() as conn:
            # coordinators opening a new knowledge base at once migrate it one at a time; each reads the revision
            # again inside its transaction (SQLite's BEGIN IMMEDIATE serialises this already)
            if engine.dialect.name == "postgresql":
                conn.exec_driver_sql(f"SELECT pg_advisory_xact_lock({_MIGRATION_LOCK})")
            cfg.attributes["connection"] = conn
            command.upgrade(cfg, "head")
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
