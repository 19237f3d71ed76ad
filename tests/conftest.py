import os

import pytest

from tests.postgres import start_or_skip

# pytest-xdist's workers (`make test` runs them) inherit COLUMNS=80 and LINES=24; the CLI honours an explicit
# COLUMNS, and the tests of what it prints on a pipe (and the subprocesses they start) expect what a pipe
# without it gets, as in a plain `pytest` run.
for _name in ("COLUMNS", "LINES"):
    os.environ.pop(_name, None)

BACKENDS = ["sqlite", "postgresql"]


@pytest.fixture(scope="session")
def postgres_server():
    server = start_or_skip()
    yield server
    server.stop()


@pytest.fixture(params=BACKENDS)
def database_url(request, tmp_path) -> str:
    """A fresh, empty knowledge base on each back end: a SQLite file, and a database on a throwaway server."""
    if request.param == "sqlite":
        return f"sqlite:///{tmp_path / 'kb.db'}"
    return request.getfixturevalue("postgres_server").database()


@pytest.fixture
def few_distillation_steps(monkeypatch):
    """The value-based operators' distillation in 25 steps rather than 400: for the tests of an experiment's
    plumbing at a tiny scale, where the student's fit does not matter (a forked worker inherits it too)."""
    from lifelong.composition import value

    monkeypatch.setattr(value, "DISTILL_STEPS", 25)
