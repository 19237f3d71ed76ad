"""``lifelong report --html`` opened in a real browser: headless Chromium (Debian's ``chromium``, driven by
Playwright) loads every page of a small library's site and checks what a reader would notice: console errors,
links and images that do not resolve, numbers that differ from ``report --json`` and ``show --json``, a
lineage graph missing a stored parent link, and markup taken from a user's text.

``.ci/run`` installs Chromium where a machine lacks it; elsewhere the test skips, unless ``$CI`` is set.
``LIFELONG_SCREENSHOTS=docs/figures`` also writes the screenshots docs/ shows there.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from urllib.parse import unquote, urlparse

import pytest

from lifelong import Budget, experiments
from lifelong.experiments import SCALES
from tests.helpers import invoke, small_library, snapshot, tiny_scale

EVIL = "<script>alert(1)</script> & \"quoted\" 'too'"


def _chromium() -> str:
    found = next((p for p in map(shutil.which, ("chromium", "chromium-browser")) if p), None)
    try:
        import playwright  # noqa: F401
    except ImportError:
        found = None
    if found is None:
        if os.environ.get("CI"):
            pytest.fail("CI must run the browser test: install Debian's chromium and playwright (.ci/run does)")
        pytest.skip("no chromium or playwright here (apt-get install chromium; pip install playwright)")
    return found


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """A small library: p1 and p3, C1 composed and fine-tuned, C1 from scratch, tests with a random baseline on
    the same seeds, a tiny Table III, and a task whose description is markup; then its site."""
    tmp = tmp_path_factory.mktemp("site")
    db = tmp / "kb.db"
    lib = small_library(db, ("p1", "p3"), Budget(1, 128))
    composed = lib.compose("C1", method="1", executor="inline")
    tuned = lib.compose("C1", method="1", fine_tune=Budget(1, 128), executor="inline")
    scratch = lib.train("C1", budget=Budget(1, 128), executor="inline")[0]
    lib.close()
    test = ("--trials", "3", "--episodes", "1", "--steps", "60")
    for target in (composed, tuned, scratch):
        assert invoke(db, "evaluate", str(target), *test).exit_code == 0
    assert invoke(db, "evaluate", "C1", "--random", *test).exit_code == 0
    assert invoke(db, "evaluate", "1", "--on", "C1", *test).exit_code == 0
    with pytest.MonkeyPatch.context() as mp:
        mp.setitem(SCALES, "tiny", tiny_scale(1, 128, 2, 1, 40))
        from lifelong.composition import value

        mp.setattr(value, "DISTILL_STEPS", 25)
        r = invoke(db, "experiment", "table3", "--scale", "tiny", "--executor", "inline", "--figures",
                   str(tmp / "figures"), "--html", str(tmp / "table3"))
        assert r.exit_code == 0, r.output
    r = invoke(db, "add-task", "evil", "--reward", "lifelong.rewards:avoid_black", "--features", "gL", "--features",
               "gC", "--features", "gR", "--arena", "Test_Arena_1", "--description", EVIL)
    assert r.exit_code == 0, r.output
    before = snapshot(tmp)
    refused = invoke(db, "add-task", "<script>alert(1)</script>", "--reward", "lifelong.rewards:avoid_black",
                     "--features", "gL", "--arena", "Test_Arena_1")
    assert refused.exit_code == 2 and snapshot(tmp) == before  # such a name is refused, and nothing stored
    r = invoke(db, "report", "--html", str(tmp / "site"))
    assert r.exit_code == 0, r.output
    report = json.loads(invoke(db, "report", "--json").stdout)
    shown = {k["id"]: json.loads(invoke(db, "show", str(k["id"]), "--json").stdout)
             for t in report for k in t["skills"]}
    return tmp / "site", tmp / "table3", report, shown


@pytest.fixture(scope="module")
def browser():
    executable = _chromium()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=executable, args=["--no-sandbox", "--disable-gpu"])
        yield b
        b.close()


def _open(browser, path: Path):
    """The page at ``path``, with every console error, page error and failed request it caused."""
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    problems: list[str] = []
    page.on("console", lambda m: problems.append(f"console {m.type}: {m.text}") if m.type == "error" else None)
    page.on("pageerror", lambda e: problems.append(f"page error: {e}"))
    page.on("requestfailed", lambda r: problems.append(f"failed request: {r.url}"))
    page.goto(path.as_uri())
    page.wait_for_load_state("load")
    return page, problems


def _local(url: str) -> Path:
    return Path(unquote(urlparse(url).path))


def test_every_page_loads_cleanly_and_every_link_and_image_resolves(site, browser):
    root, alone, _, _ = site
    files = sorted(root.rglob("*.html")) + sorted(alone.rglob("*.html"))
    assert {p.parent.name for p in files} >= {"site", "tasks", "skills", "experiments", "table3"}
    page, problems = _open(browser, files[0])  # one tab visits every page: a new one each costs more than the page
    for path in files:
        problems.clear()
        page.goto(path.as_uri())
        links = page.eval_on_selector_all("a", "els => els.map(a => new URL(a.getAttribute('href'), "
                                          "document.baseURI).href)")
        images = page.eval_on_selector_all("img", "els => els.map(i => [i.src, i.complete && i.naturalWidth > 0])")
        assert page.eval_on_selector_all("script", "els => els.length") == 0, path
        assert problems == [], f"{path}: {problems}"
        for link in links:
            assert link.startswith("file://") and _local(link).exists(), f"{path}: {link} does not resolve"
        for src, loaded in images:
            assert loaded, f"{path}: image {src} did not load"


def test_a_task_page_shows_the_stored_numbers_and_every_parent_link(site, browser):
    root, _, report, shown = site
    c1 = next(t for t in report if t["name"] == "C1")
    page, problems = _open(browser, root / "tasks" / "C1.html")
    skill_rows = page.eval_on_selector_all("tr.skill-row", "els => els.map(e => +e.dataset.skill)")
    assert skill_rows == [k["id"] for k in c1["skills"]]
    rows = page.eval_on_selector_all("tr.evaluation", """els => els.map(e => ({
        skill: +e.dataset.skill, index: +e.dataset.index,
        mean: e.querySelector('[data-mean]').dataset.mean, meanText: e.querySelector('[data-mean]').textContent,
        std: e.querySelector('[data-std]').dataset.std,
        normalized: (e.querySelector('[data-normalized]') || {dataset: {}}).dataset.normalized}))""")
    stored = [(k, i, e) for k, info in shown.items() for i, e in enumerate(info["evaluations"]) if e["task"] == "C1"]
    assert len(rows) == len(stored) > 0
    for row in rows:
        e = shown[row["skill"]]["evaluations"][row["index"]]
        assert float(row["mean"]) == e["mean"] and float(row["std"]) == e["std"]
        assert row["meanText"] == f"{e['mean']:.2f}"
    # the composed, fine-tuned and scratch skills share the random baseline's seeds: all three are normalized,
    # the scratch skill to exactly 1
    normalized = {r["skill"]: float(r["normalized"]) for r in rows if r.get("normalized") is not None}
    scratch = next(k["id"] for k in c1["skills"] if k["origin"] == "trained")
    assert len(normalized) >= 3 and normalized[scratch] == pytest.approx(1.0)
    nodes = page.eval_on_selector_all("figure.lineage .node", "els => els.map(e => +e.dataset.skill)")
    edges = page.eval_on_selector_all("figure.lineage .edge", "els => els.map(e => [+e.dataset.child, "
                                      "+e.dataset.parent, e.dataset.role])")
    expected = sorted([k, p["skill"], p["role"]] for k in nodes for p in shown[k]["parents"])
    assert sorted(edges) == expected and len(expected) >= 3  # C1's composition (2 links) and fine-tuning (1)
    index, _ = _open(browser, root / "index.html")
    counts = dict(index.eval_on_selector_all("tr.task-row", "els => els.map(e => [e.dataset.task, "
                                             "+e.dataset.skills])"))
    assert {t["name"]: len(t["skills"]) for t in report if not t.get("builtin")} == {
        name: n for name, n in counts.items() if name in {t["name"] for t in report if not t.get("builtin")}}
    shots = os.environ.get("LIFELONG_SCREENSHOTS")
    if shots:
        index.screenshot(path=str(Path(shots) / "site_index.png"), full_page=False)
        page.screenshot(path=str(Path(shots) / "site_task.png"), full_page=False)
    assert problems == []


def test_text_a_user_wrote_is_shown_as_text(site, browser):
    root, _, _, _ = site
    page, _ = _open(browser, root / "tasks" / "evil.html")
    assert EVIL in page.inner_text("main")
    assert page.eval_on_selector_all("script", "els => els.length") == 0


def test_the_experiment_is_linked_from_the_index_and_shows_its_table(site, browser):
    root, alone, _, _ = site
    name = "table3-tiny"
    page, _ = _open(browser, root / "index.html")
    assert f"experiments/{name}.html" in page.eval_on_selector_all("ul.experiments a",
                                                                 "els => els.map(a => a.getAttribute('href'))")[0]
    stored = json.loads((root / "experiments" / f"{name}.json").read_text())
    assert stored["experiment"] == "table3" and experiments.result_name(stored) == name
    for where in (root / "experiments" / f"{name}.html", alone / "index.html"):
        page, _ = _open(browser, where)
        cells = page.eval_on_selector_all("table.experiment tbody tr", "els => els.length")
        assert cells == len(experiments.table(stored)[2])
        assert page.eval_on_selector_all("img", "els => els.length") >= 1
