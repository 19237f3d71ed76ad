"""lifelong diagnose: its parts on known inputs, and the command on a stored composition."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from lifelong.measure.diagnostics import DWELL_STEPS, _dwell_spots, barrier_height

DATABASE = Path(__file__).parents[1] / "data" / "kb-2026-12-15.db"
EXE = str(Path(sys.executable).with_name("lifelong"))


def test_barrier_height_is_the_sag_below_the_line_between_the_ends():
    assert barrier_height([1.0, 0.5, 1.0]) == 0.5
    assert barrier_height([0.0, 0.5, 1.0]) == 0.0  # on the line
    assert barrier_height([0.0, 1.0, 0.0]) == 0.0  # above it


def test_dwell_spots_count_only_long_stays():
    stay, moving = [(3, 4)] * (DWELL_STEPS + 5), [(i, 0) for i in range(50)]
    spots = _dwell_spots([moving + stay + moving, [(1, 1)] * (DWELL_STEPS - 1)])
    assert [(round(s.x, 3), round(s.y, 3), s.steps) for s in spots] == [(0.175, 0.225, DWELL_STEPS + 5)]


def test_diagnose_explains_a_stored_composition_and_stores_only_the_kind(tmp_path):
    from lifelong import Library

    db = tmp_path / "kb.db"
    shutil.copy(DATABASE, db)
    Library(str(db)).close()  # opening migrates an older database to the head, once

    def report() -> list[dict]:
        return json.loads(subprocess.run([EXE, "--db", str(db), "report", "--json"], capture_output=True,
                                         text=True, check=True).stdout)

    before = report()
    r = subprocess.run([EXE, "--db", str(db), "diagnose", "C1", "--trials", "2", "--steps", "300", "--figure",
                        str(tmp_path / "d.png"), "--json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["task"] == "C1" and 0 <= d["conflict_rate"] <= 1 and set(d["failure_share"]) == {"p1", "p3"}
    assert len(d["barrier"]["p1|p3"]) == 5 and (tmp_path / "d.png").exists()
    assert all(set(c["wanted"]) == {"p1", "p3"} for c in d["conflicts"])
    kind = d["kind"]
    assert kind["kind"] in ("complementary", "contradictory", "disjoint") and kind["states"] == 600
    assert kind["agree"] + kind["opposed"] + kind["indifferent"] + kind["other"] == pytest.approx(1.0)
    after = report()
    assert [t | {"measured_kind": None} for t in after] == before  # no skill, evaluation or task but the kind
    assert next(t for t in after if t["name"] == "C1")["measured_kind"]["kind"] == kind["kind"]
    bad = subprocess.run([EXE, "--db", str(db), "diagnose", "p1"], capture_output=True, text=True)
    assert bad.returncode == 2 and "primitive" in bad.stderr
