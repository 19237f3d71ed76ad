"""``lifelong experiment kinds`` end to end at a tiny scale: every compound of each kind and the ORs."""

import json

import pytest

from lifelong import Budget, Library, experiments
from lifelong.experiments.kinds import built_as, fine_tune_budget
from lifelong.experiments.scales import SCALES
from tests.helpers import invoke, tiny_scale

pytestmark = pytest.mark.slow  # a minute of training and composing


@pytest.mark.usefixtures("few_distillation_steps")
def test_kinds_runs_every_compound_resumes_and_renders(tmp_path, monkeypatch):
    from lifelong.cli import main

    monkeypatch.setitem(experiments.SCALES, "tiny", tiny_scale(1, 128, 1, 1, 50))
    monkeypatch.setattr(main, "HEARTBEAT_S", 1.0)  # stderr is not a terminal here: a line a second
    db = tmp_path / "kb.db"
    r = invoke(db, "experiment", "kinds", "--scale", "tiny", "--json", "--markdown", str(tmp_path / "k.md"),
               "--figures", str(tmp_path / "fig"))
    assert r.exit_code == 0, r.output
    assert "experiment kinds: still running" in r.output and "skills in the knowledge base" in r.output
    result = json.loads(r.stdout)
    rows = {row["task"]: row for row in result["rows"]}
    assert set(rows) == set(built_as()) and len(rows) == 12
    for name, row in rows.items():
        assert row["measured"]["kind"] in ("complementary", "contradictory", "disjoint"), name
        assert set(row["alone"]) == set(row["constituents"])
        assert {"m1 + fine-tune 2%", "m1 + fine-tune 10%"} <= set(row["variants"])
        m1 = row["variants"]["m1"]
        assert 0 <= m1["entropy"] <= 1 and set(m1["own"]) == set(row["constituents"])
        bta = "or-max" if row["kind"] == "or" else "and-min"
        assert bta in row["variants"] and ({"or-max", "and-min"} - {bta}).isdisjoint(row["variants"])
    assert rows["O1"]["kind"] == "or" and rows["X-light"]["built_as"] == "contradictory"
    assert rows["O1"]["seeds"] == [50_000] and len(rows["O1"]["skills"]["scratch"]) == 1
    assert len(rows["O1"]["variants"]["or-max"]["per_trial"]) == 1
    assert set(result["by_kind"]) == {"contradictory", "complementary", "disjoint", "or"}
    assert (tmp_path / "fig" / "kinds_tiny.png").exists() and "| O1 = p1 ∨ p3 |" in (tmp_path / "k.md").read_text()
    skills = sum(len(t.skills) for t in Library(str(db)).report())
    again = invoke(db, "experiment", "kinds", "--scale", "tiny", "--compound", "O1", "--json")
    assert again.exit_code == 0, again.output
    assert sum(len(t.skills) for t in Library(str(db)).report()) == skills  # a rerun trains nothing
    assert json.loads(again.stdout)["rows"][0]["scratch"] == rows["O1"]["scratch"]


def test_kinds_refuses_what_it_cannot_run(tmp_path):
    db = tmp_path / "kb.db"
    r = invoke(db, "experiment", "kinds", "--compound", "Q9")
    assert r.exit_code == 2 and "Q9 not among its compounds" in r.output
    r = invoke(db, "experiment", "table3", "--compound", "O1")
    assert r.exit_code == 2 and "No such option: --compound" in r.output
    r = invoke(db, "experiment", "kinds", "--robot", "turtlebot3-burger")
    assert r.exit_code == 2 and "e-puck's compounds" in r.output


def test_fine_tuning_budgets_are_shares_of_scratchs_steps():
    quick = SCALES["quick"]  # 20 x 5,000 steps
    assert fine_tune_budget(quick, 0.02) == Budget(1, 2000) and fine_tune_budget(quick, 0.10) == Budget(2, 5000)
