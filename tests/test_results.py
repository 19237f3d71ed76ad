"""docs/results.md's generated tables are their data (docs/results/*.json), and ``lifelong results check`` sees
a stored number that the code no longer gives, naming its row."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from lifelong.experiments import records

ROOT = Path(__file__).resolve().parents[1]
CHECKED_IN_CI = ["stream-paper-quick"]
"""The stored results that rerun in CI (seconds each); the others by the same command on demand
(docs/reproducibility.md says how long each takes)."""


def test_every_result_block_in_the_docs_is_its_data_and_every_result_has_a_block():
    doc = (ROOT / "docs" / "results.md").read_text()
    folder = ROOT / "docs" / "results"
    names = records.blocks_in(doc)
    assert sorted(names) == records.stored_names(folder), "each docs/results/*.json has one block in results.md"
    stored = [records.load(n, folder) for n in names]
    assert records.rendered(doc, stored) == doc, "docs/results.md drifted from its data: lifelong results render"
    for record in stored:
        assert record.command[:1] != ["--db"] and "experiment" in record.command and record.skills


def lifelong(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "lifelong", *args], cwd=cwd, capture_output=True, text=True,
                          env=os.environ | {"PYTHONPATH": str(ROOT)}, timeout=900)


@pytest.mark.slow
def test_the_check_names_the_row_whose_stored_number_the_code_no_longer_gives(tmp_path):
    args = ["--plugin", "tests.data.tiny_scale", "experiment", "stream", "--scale", "tiny", "--executor", "inline"]
    r = lifelong("results", "record", "tiny-stream", "--dir", str(tmp_path), "--doc", str(tmp_path / "none.md"),
                 "--", *args)
    assert r.returncode == 0, r.stderr
    path = tmp_path / "tiny-stream.json"
    stored = json.loads(path.read_text())
    assert stored["command"] == args and stored["skills"] and stored["result"]["experiment"] == "stream"
    stored["result"]["rows"][3]["steps"]["scratch"] += 1
    stored["skills"][sorted(stored["skills"])[0]] = "0" * 64
    path.write_text(json.dumps(stored))
    r = lifelong("results", "check", "--dir", str(tmp_path), "--doc", str(tmp_path / "none.md"))
    assert r.returncode == 1, r.stdout + r.stderr
    lines = r.stdout.splitlines()
    assert lines[0].startswith("tiny-stream: 2 values differ")
    assert any(line.strip().startswith("result.rows[3].steps.scratch: stored ") for line in lines), r.stdout
    assert any(line.strip().startswith(f"skills.{sorted(stored['skills'])[0]}: stored '000") for line in lines)
    r = lifelong("results", "check", "--update", "--dir", str(tmp_path), "--doc", str(tmp_path / "none.md"))
    assert r.returncode == 0 and lifelong("results", "check", "--dir", str(tmp_path), "--doc",
                                          str(tmp_path / "none.md")).returncode == 0


@pytest.mark.slow
@pytest.mark.parametrize("name", CHECKED_IN_CI)
def test_a_quick_result_in_the_docs_is_what_todays_code_gives(name):
    r = lifelong("results", "check", name)
    assert r.returncode == 0, r.stdout + r.stderr
