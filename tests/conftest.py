import os

import pytest

from tests.postgres import start_or_skip

# pytest-xdist's workers (`make test` runs them) inherit COLUMNS=80 and LINES=24; the CLI honours an explicit
# COLUMNS, and the tests of what it prints on a pipe (and the subprocesses they start) expect what a pipe
# without it gets, as in a plain `pytest` run.
for _name in ("COLUMNS", "LINES"):
    os.environ.pop(_name, None)

BACKENDS = ["sqlite", "postgresql"]

LONGEST_FIRST = ("tests/test_readme.py", "tests/cli/test_signals.py", "tests/skills_db/test_repository.py",
                 "tests/cli/test_fuzz.py", "tests/lifelong/test_experiments.py", "tests/test_extending.py",
                 "tests/cli/test_bad_input.py", "tests/cli/test_extras_plugin.py", "tests/lifelong/test_ray_cluster.py")
"""The test files that take longest (``pytest --durations``), in that order. ``make test`` hands whole files to
its workers in collection order, and the README's file, collected last, kept one worker busy for five minutes
after the other had finished; handed out longest first, the workers end together."""


def pytest_collection_modifyitems(items):
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.nodeid.split("::")[0], len(rank)))  # stable: the rest keep order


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
