import multiprocessing
import os
import signal
import time

import pytest
import torch
from lifelong.skills_db import (
    Conflict,
    CorruptWeights,
    NewRun,
    NewSkill,
    NotFound,
    SchemaTooNew,
    open_engine,
    schema_head,
)
from lifelong.skills_db import repository as repo
from lifelong.skills_db.models import SkillRow
from sqlalchemy import func, select
from sqlalchemy.orm import Session


def task(name, constituents=()):
    return {"name": name, "kind": "and" if constituents else "primitive", "features": ["c"],
            "scaffold_arena": {"name": "a"}, "test_arena": {"name": "b"}}


def skill(value=1.0):
    return NewSkill("trained", 1, ["c"], {"inputs": 1}, {}, "a", {"w": torch.full((4,), value)},
                    {"w": torch.zeros(4)})


@pytest.fixture
def engine(database_url):
    """A fresh knowledge base on each back end (tests/conftest.py): every test here runs on both."""
    engine = open_engine(database_url)
    yield engine
    engine.dispose()


def test_roundtrip_lineage_and_latest(engine):
    with Session(engine) as s, s.begin():
        repo.add_task(s, task("p1"))
        repo.add_task(s, task("p3"))
        repo.add_task(s, task("C1"), ["p1", "p3"])
        a = repo.add_skill(s, "p1", skill(1.0), run=NewRun(2, 10, [1.0, 2.0], 20, 0.1, "0.1"))
        b = repo.add_skill(s, "p3", skill(3.0))
        c = repo.add_skill(s, "C1", NewSkill("composed", 1, ["c"], {}, {}, "-", {"w": torch.ones(4)},
                                             {"w": torch.ones(4)}, method="1"),
                           parents=[(a.id, "constituent"), (b.id, "constituent")])
        composed_id = c.id
    with Session(engine) as s:
        latest = repo.latest_skill(s, "C1", origin="composed")
        assert latest.id == composed_id and [p.parent.task.name for p in latest.parents] == ["p1", "p3"]
        actor, _ = repo.load_weights(repo.latest_skill(s, "p1"))
        assert torch.equal(actor["w"], torch.ones(4))
        rows = repo.report(s)
        assert [t.name for t in rows] == ["p1", "p3", "C1"] and rows[2].constituents[0].name == "p1"


def test_unknown_name_suggests(engine):
    with Session(engine) as s, s.begin():
        repo.add_task(s, task("p1"))
    with Session(engine) as s, pytest.raises(NotFound, match="did you mean p1"):
        repo.get_task(s, "p11")


def test_refusals_leave_the_database_unchanged(engine):
    with Session(engine) as s, s.begin():
        repo.add_task(s, task("p1"))
        repo.add_task(s, task("p3"))
        repo.add_task(s, task("C1"), ["p1", "p3"])
    for bad in (lambda s: repo.add_task(s, task("p1")), lambda s: repo.add_task(s, task("C9"), ["p1", "pX"])):
        with pytest.raises(Conflict), Session(engine) as s, s.begin():
            bad(s)
    with Session(engine) as s:
        assert [t.name for t in repo.list_tasks(s)] == ["p1", "p3", "C1"]


def test_skill_write_is_one_transaction(engine):
    with Session(engine) as s, s.begin():
        repo.add_task(s, task("p1"))
    with pytest.raises(Conflict), Session(engine) as s, s.begin():
        repo.add_skill(s, "p1", skill(), parents=[(999, "constituent")])
    with Session(engine) as s:
        assert s.scalar(select(func.count(SkillRow.id))) == 0


def test_altered_blob_is_detected(engine):
    with Session(engine) as s, s.begin():
        repo.add_task(s, task("p1"))
        sid = repo.add_skill(s, "p1", skill()).id
    with Session(engine) as s, s.begin():
        row = s.get(SkillRow, sid)
        blob = bytearray(row.actor_weights)
        blob[-1] ^= 0xFF
        row.actor_weights = bytes(blob)
    with Session(engine) as s, pytest.raises(CorruptWeights, match=f"skill {sid}"):
        repo.load_weights(repo.get_skill(s, sid))


def test_newer_schema_is_refused_and_left_untouched(engine, database_url, tmp_path):
    with engine.begin() as conn:
        conn.exec_driver_sql("UPDATE alembic_version SET version_num = '9999'")
    engine.dispose()
    before = (tmp_path / "kb.db").read_bytes() if database_url.startswith("sqlite") else None
    with pytest.raises(SchemaTooNew, match="upgrade"):
        open_engine(database_url)
    if before is not None:
        assert (tmp_path / "kb.db").read_bytes() == before
    with engine.connect() as conn:
        assert conn.exec_driver_sql("SELECT version_num FROM alembic_version").scalar() == "9999"


def test_schema_is_at_the_migration_head(engine):
    with engine.connect() as conn:
        assert conn.exec_driver_sql("SELECT version_num FROM alembic_version").scalar() == schema_head()


def _writer(url, name, n):
    engine = open_engine(url)
    for i in range(n):
        with Session(engine) as s, s.begin():
            repo.add_skill(s, name, skill(float(i)))


def test_coordinators_writing_at_once_lose_nothing_and_number_versions_gaplessly(engine, database_url):
    """4 coordinators (separate processes, each with its own engine) store 50 skills each, into one task and
    into their own, at once: no IntegrityError or deadlock, nothing lost, versions unique and gapless."""
    with Session(engine) as s, s.begin():
        for name in ("shared", "a", "b"):
            repo.add_task(s, task(name))
    engine.dispose()
    ctx = multiprocessing.get_context("fork")
    procs = [ctx.Process(target=_writer, args=(database_url, name, 50)) for name in ("shared", "shared", "a", "b")]
    for p in procs:
        p.start()
    for p in procs:
        p.join(120)
    assert [p.exitcode for p in procs] == [0, 0, 0, 0]
    with Session(engine) as s:
        for name, count in (("shared", 100), ("a", 50), ("b", 50)):
            versions = sorted(k.version for k in repo.get_task(s, name).skills)
            assert versions == list(range(1, count + 1)), name


def _slow_writer(url):
    engine = open_engine(url)
    with Session(engine) as s, s.begin():
        repo.add_skill(s, "p1", skill())
        time.sleep(30)  # killed here, mid-transaction


def test_sigkill_mid_write_leaves_no_half_skill(engine, database_url):
    with Session(engine) as s, s.begin():
        repo.add_task(s, task("p1"))
    engine.dispose()
    proc = multiprocessing.get_context("fork").Process(target=_slow_writer, args=(database_url,))
    proc.start()
    time.sleep(2)
    os.kill(proc.pid, signal.SIGKILL)
    proc.join()
    with Session(engine) as s, s.begin():
        assert s.scalar(select(func.count(SkillRow.id))) == 0
        repo.add_skill(s, "p1", skill())  # and the database still takes writes, its lock released
        assert repo.latest_skill(s, "p1").version == 1


def test_an_evaluation_is_found_only_with_its_draws(engine):
    with Session(engine) as s, s.begin():
        repo.add_task(s, task("p1"))
        k = repo.add_skill(s, "p1", skill()).id
        repo.add_evaluation(s, k, "a", [[1.0]], [7], 10, "p1")  # as stored before evaluations said
        repo.add_evaluation(s, k, "a", [[2.0]], [7], 10, "p1", "per-trial")
    with Session(engine) as s:
        assert repo.find_evaluation(s, k, "p1", "a", 1, 10, [7]).per_trial == [[1.0]]
        assert repo.find_evaluation(s, k, "p1", "a", 1, 10, [7], "per-trial").per_trial == [[2.0]]
        assert repo.find_evaluation(s, k, "p1", "a", 1, 10, [7], "other") is None


def test_migrations_match_the_models(engine):
    from alembic.autogenerate import compare_metadata
    from alembic.runtime.migration import MigrationContext
    from lifelong.skills_db.models import Base

    with engine.connect() as conn:
        diff = compare_metadata(MigrationContext.configure(conn), Base.metadata)
    assert diff == [], f"models and migrations differ: add a migration for {diff}"


REVISIONS = ["0001", "0002", "0003", "0004", "0005", "0006", "0007", "0008", "0009"]


@pytest.mark.parametrize("start", [None, *REVISIONS[:-1]], ids=["empty", *REVISIONS[:-1]])
def test_migrations_apply_from_empty_and_from_every_earlier_revision(database_url, start):
    from alembic import command
    from lifelong.skills_db.database import _alembic_config
    from sqlalchemy import create_engine, inspect

    assert REVISIONS[-1] == schema_head(), "add the new revision to REVISIONS"
    old = create_engine(database_url)
    if start is not None:
        cfg = _alembic_config()
        with old.begin() as conn:
            cfg.attributes["connection"] = conn
            command.upgrade(cfg, start)
        assert ("tag" in {c["name"] for c in inspect(old).get_columns("skills")}) == (start >= "0002")
    old.dispose()
    engine = open_engine(database_url)  # opening migrates to the head
    columns = {c["name"] for c in inspect(engine).get_columns("skills")}
    assert {"tag", "fidelity"} <= columns and "draws" in {c["name"] for c in inspect(engine).get_columns("evaluations")}
    with engine.connect() as conn:
        assert conn.exec_driver_sql("SELECT version_num FROM alembic_version").scalar() == schema_head()
    engine.dispose()


def _coordinator(url, seed0):
    """A coordinator as a user runs one: its own Library, training and composing the paper's tasks."""
    from lifelong import Budget, Library
    from lifelong.agents.config import A2CConfig

    lib = Library(url)
    tiny = A2CConfig(robots=2, n_steps=2)
    for i in range(25):
        (p1,) = lib.train("p1", budget=Budget(1, 8), seed=seed0 + i, config=tiny, executor="inline")
        # from its own p1: a composition of skills already composed would return the stored skill
        lib.compose("C1", train_missing=True, budget=Budget(1, 8), executor="inline", skills={"p1": p1})


def test_coordinators_train_and_compose_the_same_tasks_at_once(database_url):
    """4 Libraries in 4 processes, on a fresh knowledge base (they race to store the paper's tasks too), each
    storing 25 trained p1 skills and 25 composed C1 skills: nothing lost, versions unique and gapless."""
    ctx = multiprocessing.get_context("fork")
    procs = [ctx.Process(target=_coordinator, args=(database_url, 100 * k)) for k in range(4)]
    for p in procs:
        p.start()
    for p in procs:
        p.join(300)
    assert [p.exitcode for p in procs] == [0, 0, 0, 0]
    engine = open_engine(database_url)
    with Session(engine) as s:
        p1 = sorted(k.version for k in repo.get_task(s, "p1").skills)
        c1 = [k for k in repo.get_task(s, "C1").skills if k.origin == "composed"]
        assert p1 == list(range(1, 101)) and len(c1) == 100
        assert sorted(k.version for k in repo.get_task(s, "C1").skills) == list(range(1, 101))
        assert sorted(t.name for t in repo.list_tasks(s)) == ["C1", "C2", "C3", "C4", "p1", "p2", "p3"]
    engine.dispose()


@pytest.mark.slow
def test_two_coordinators_train_the_same_runs_once(database_url):
    """Two `compose C1 --train-missing` at once on one fresh knowledge base: p1 and p3 are trained once (one
    coordinator holds each run's lease, the other waits and reuses the result), and both compositions are built
    from those skills. Then two identical `train p2` at once store one skill each, not two."""
    import json
    import subprocess
    import sys
    import time
    from functools import partial
    from pathlib import Path

    from lifelong import Library

    Library(database_url).close()
    exe = str(Path(sys.executable).with_name("lifelong"))

    def leased() -> bool:
        store = Library(database_url).store
        try:
            if store.lease_dir is not None:
                return store.lease_dir.is_dir() and any(store.lease_dir.iterdir())
            from lifelong.skills_db.models import LeaseRow

            with store.read() as s:
                return s.query(LeaseRow).count() > 0
        finally:
            store.close()

    def at_once(*args: str) -> list[str]:
        """The second coordinator starts once the first holds a lease, so that they overlap however loaded the
        machine is (each run trains for seconds, far longer than a command takes to start)."""
        start = partial(subprocess.Popen, [exe, "--db", database_url, *args], stdout=subprocess.PIPE,
                        stderr=subprocess.PIPE, text=True)
        first = start()
        while not leased():
            assert first.poll() is None, first.communicate()
            time.sleep(0.05)
        procs = [first, start()]
        outs = [p.communicate(timeout=600) for p in procs]
        assert [p.returncode for p in procs] == [0, 0], [err for _, err in outs]
        return [out for out, _ in outs]

    at_once("compose", "C1", "--train-missing", "--episodes", "10", "--steps", "20000")
    lib = Library(database_url)
    report = {t.name: t for t in lib.report()}
    assert len(report["p1"].skills) == 1 and len(report["p3"].skills) == 1
    composed = [k.id for k in report["C1"].skills]
    parents = {tuple(p.skill for p in lib.skill_info(k).parents) for k in composed}
    # one composition, which the second returns (or, where both composed at the same moment, two equal ones)
    assert len(composed) in (1, 2) and parents == {(report["p1"].skills[0].id, report["p3"].skills[0].id)}
    outs = at_once("train", "p2", "--episodes", "50", "--steps", "20000", "--trials", "2", "--executor", "inline")
    assert len({tuple(json.loads(o)["skills"]) for o in outs}) == 1  # both return the same two skills
    assert len({t.name: t for t in lib.report()}["p2"].skills) == 2
    lib.close()


def test_the_revisions_read_without_alembic_are_alembics():
    from alembic.script import ScriptDirectory
    from lifelong.skills_db.database import _alembic_config, known_revisions

    script = ScriptDirectory.from_config(_alembic_config())
    assert known_revisions() == [r.revision for r in reversed(list(script.walk_revisions()))]
    assert schema_head() == script.get_current_head()
