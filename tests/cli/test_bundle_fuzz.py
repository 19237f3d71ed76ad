"""Hypothesis fuzz of bundle bytes and fields: every case is a faithful import or a refusal (exit 2 in the CLI)
with the knowledge base byte-identical. The manifest is recomputed after most changes, so the content check, not
the sha256, has to catch them. ``FUZZ_EXAMPLES`` cases a run (1,000 by default; the seed is pytest's
``--hypothesis-seed``, printed by ``make test``)."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import zipfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lifelong import Budget, InputError, Library, TrainRun
from lifelong.rooms.bundle_check import check_bundle
from tests.helpers import invoke, snapshot

pytestmark = pytest.mark.slow  # make test-fast leaves these out

EXAMPLES = int(os.environ.get("FUZZ_EXAMPLES", "1000"))
OUTCOMES = {"refused by the content check": 0, "refused by the manifest": 0, "refused at import": 0,
            "imported faithfully": 0}


@pytest.fixture(scope="module")
def source(tmp_path_factory) -> tuple[dict[str, bytes], Path]:
    """A bundle's parts (a composed C1 skill with its constituents) and an empty knowledge base to import into."""
    folder = tmp_path_factory.mktemp("bundle-fuzz")
    lib = Library(str(folder / "src.db"))
    ids = lib.train_tagged([TrainRun("f/p1", "p1"), TrainRun("f/p3", "p3")], Budget(1, 64), "inline")
    composed = lib.compose_skills("C1", [ids["f/p1"], ids["f/p3"]], "1")
    lib.evaluate(composed, trials=1, episodes=1, steps=20)
    lib.close()
    assert invoke(folder / "src.db", "export", str(composed), "--to", str(folder / "b.zip")).exit_code == 0
    Library(str(folder / "empty.db")).close()
    with zipfile.ZipFile(folder / "b.zip") as zf:
        return {n: zf.read(n) for n in zf.namelist()}, folder / "empty.db"


JSON = st.recursive(st.one_of(st.none(), st.booleans(), st.integers(-3, 20), st.floats(allow_nan=True),
                              st.text(max_size=6),
                              # beyond what a column holds: 64-bit and larger integers, long strings, NUL
                              st.sampled_from([2**31, 2**63, -(2**63), 10**30, "x" * 300, "a\x00b", 50_000_000])),
                    lambda inner: st.one_of(st.lists(inner, max_size=3), st.dictionaries(st.text(max_size=4), inner,
                                                                                        max_size=3)), max_leaves=6)
METADATA = ("skills.json", "tasks.json", "initializations.json")


@st.composite
def damaged(draw, parts: dict[str, bytes]) -> tuple[dict[str, bytes], bool]:
    """(parts after one to three changes, whether the manifest was recomputed to agree)."""
    parts = dict(parts)
    for _ in range(draw(st.integers(1, 3))):
        how = draw(st.sampled_from(["field", "field", "drop", "bytes"]))
        if how == "bytes":
            name = draw(st.sampled_from(sorted(n for n in parts if n != "manifest.json")))
            blob = bytearray(parts[name])
            if blob:
                at = draw(st.integers(0, len(blob) - 1))
                blob[at] = draw(st.integers(0, 255))
            parts[name] = bytes(blob)
            continue
        name = draw(st.sampled_from(METADATA))
        try:
            records = json.loads(parts[name])
        except ValueError:  # an earlier byte change broke this part's JSON: it stays broken
            continue
        if not isinstance(records, list) or not records or not isinstance(records[0], dict):
            continue
        record = records[draw(st.integers(0, len(records) - 1))]
        if not isinstance(record, dict) or not record:
            continue
        key = draw(st.sampled_from(sorted(record)))
        if how == "drop":
            del record[key]
        else:
            record[key] = draw(JSON)
        parts[name] = json.dumps(records).encode()
    agree = draw(st.integers(0, 9)) > 0
    if agree:
        parts["manifest.json"] = json.dumps({"format": 1, "parts": {
            n: hashlib.sha256(b).hexdigest() for n, b in parts.items() if n != "manifest.json"}}).encode()
    return parts, agree


def test_every_damaged_bundle_is_imported_faithfully_or_refused_with_the_target_untouched(source, tmp_path_factory):
    parts, empty = source
    folder = tmp_path_factory.mktemp("cases")

    @settings(max_examples=EXAMPLES, deadline=None, database=None,
              suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
    @given(st.data())
    def case(data):
        changed, agree = data.draw(damaged(parts))
        path = folder / "case.zip"
        with zipfile.ZipFile(path, "w") as zf:
            for name, blob in changed.items():
                zf.writestr(name, blob)
        try:
            check_bundle(path)  # what `lifelong import` runs before it opens the knowledge base
        except InputError as exc:
            assert str(exc) and "\n" not in str(exc)
            OUTCOMES["refused by the content check" if agree else "refused by the manifest"] += 1
            return
        target = folder / "target"
        shutil.rmtree(target, ignore_errors=True)
        target.mkdir()
        shutil.copy(empty, target / "kb.db")
        before = snapshot(target)
        lib = Library(str(target / "kb.db"))
        try:
            done = lib.import_skills(path)
        except InputError:
            lib.close()
            assert snapshot(target) == before
            OUTCOMES["refused at import"] += 1
            return
        records = {k["ref"]: k for k in json.loads(changed["skills.json"])}
        for ref, skill_id in done.skills.items():
            info = lib.skill_info(skill_id)
            k = records[int(ref)]
            assert info.actor_sha256 == hashlib.sha256(changed[k["actor"]]).hexdigest()
            assert info.features == k["features"] and info.architecture == k["architecture"]
            lib.policy(skill_id)  # its weights load
        lib.close()
        OUTCOMES["imported faithfully"] += 1

    import resource

    peak_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB on Linux
    case()
    grew = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - peak_before) / 1024
    total = sum(OUTCOMES.values())
    print(f"\nbundle fuzz: {total} cases: " + ", ".join(f"{v} {k}" for k, v in OUTCOMES.items())
          + f"; peak memory grew {grew:.0f} MB")
    assert total >= EXAMPLES
    assert grew < 500, f"the cases took {grew:.0f} MB more at their peak: a check that is not bounded"


PG_EXAMPLES = max(EXAMPLES // 10, 20)
"""The PostgreSQL lane's cases: a tenth of SQLite's (each import there is a round trip to the server)."""


@st.composite
def legal_edits(draw, parts: dict[str, bytes]) -> dict[str, bytes]:
    """Edits the check lets through, to text fields PostgreSQL holds stricter than SQLite (any characters, up to
    the column's length): run tags, evaluations' arenas, a task's description; the manifest recomputed."""
    parts = dict(parts)
    skills = json.loads(parts["skills.json"])
    text = st.text(st.characters(blacklist_characters="\x00", blacklist_categories=("Cs",)), max_size=200)
    for k in skills:
        if draw(st.booleans()):
            k["tag"] = draw(st.none() | text)
        for e in k["evaluations"]:
            e["arena"] = draw(text.map(lambda t: t[:128]))
    parts["skills.json"] = json.dumps(skills).encode()
    if draw(st.booleans()):
        tasks = json.loads(parts["tasks.json"])
        tasks[-1]["spec"]["description"] = draw(text)
        parts["tasks.json"] = json.dumps(tasks).encode()
    parts["manifest.json"] = json.dumps({"format": 1, "parts": {
        n: hashlib.sha256(b).hexdigest() for n, b in parts.items() if n != "manifest.json"}}).encode()
    return parts


def _rows(lib: Library) -> dict[str, int]:
    from lifelong.skills_db.models import EvaluationRow, InitRow, RunRow, SkillParent, SkillRow, TaskRow
    from sqlalchemy import func, select

    with lib.store.read() as s:
        return {m.__tablename__: s.scalar(select(func.count()).select_from(m))
                for m in (TaskRow, SkillRow, SkillParent, RunRow, EvaluationRow, InitRow)}


def test_every_damaged_bundle_that_passes_the_check_imports_into_postgresql_or_changes_no_row(source, postgres_server,
                                                                                              tmp_path_factory):
    """What the content check lets through meets PostgreSQL, whose columns are stricter than SQLite's (string
    lengths, 32-bit integers, no NUL): a faithful import, or an exit 2 that leaves every table's rows as they
    were."""
    parts, _ = source
    folder = tmp_path_factory.mktemp("pg-cases")
    lib = Library(postgres_server.database())
    outcomes = {"refused by the check": 0, "refused at import": 0, "imported": 0}

    @settings(max_examples=PG_EXAMPLES, deadline=None, database=None,
              suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
    @given(st.data())
    def case(data):
        changed = data.draw(legal_edits(parts)) if data.draw(st.booleans()) else data.draw(damaged(parts))[0]
        path = folder / "case.zip"
        with zipfile.ZipFile(path, "w") as zf:
            for name, blob in changed.items():
                zf.writestr(name, blob)
        try:
            check_bundle(path)
        except InputError:
            outcomes["refused by the check"] += 1
            return
        before = _rows(lib)
        try:
            lib.import_skills(path)
        except InputError as exc:
            assert "\n" not in str(exc) and _rows(lib) == before
            outcomes["refused at import"] += 1
            return
        outcomes["imported"] += 1

    case()
    lib.close()
    print(f"\nbundle fuzz on PostgreSQL: {PG_EXAMPLES} cases: " + ", ".join(f"{v} {k}" for k, v in outcomes.items()))
    assert sum(outcomes.values()) >= PG_EXAMPLES
