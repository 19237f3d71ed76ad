"""``lifelong report --html`` without a browser: where it refuses to write, what an empty library gets, a rerun
that replaces the site whole, the normalized score's interval, and the SVG it draws."""

from __future__ import annotations

import numpy as np
import pytest

from lifelong import Budget
from lifelong.experiments.stats import bootstrap_normalized
from lifelong.tools.site import MARKER, write_site
from lifelong.tools.site.pages import slug
from lifelong.tools.site.svg import Edge, Node, Series, line_chart, lineage_graph
from tests.helpers import invoke, small_library, snapshot


@pytest.mark.parametrize("where", ["a file", "under a file", "a folder of other files"])
def test_a_folder_it_may_not_replace_is_refused_in_one_line_and_nothing_changes(tmp_path, where):
    db = tmp_path / "kb.db"
    small_library(db, ("p1",), Budget(1, 64)).close()
    (tmp_path / "notes.txt").write_text("mine")
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "thesis.tex").write_text("keep me")
    target = {"a file": tmp_path / "notes.txt", "under a file": tmp_path / "notes.txt" / "site",
              "a folder of other files": tmp_path / "mine"}[where]
    before, inside = snapshot(tmp_path), snapshot(tmp_path / "mine")
    r = invoke(db, "report", "--html", str(target))
    assert r.exit_code == 2 and r.output.count("\n") == 1 and "error:" in r.output, r.output
    assert snapshot(tmp_path) == before and snapshot(tmp_path / "mine") == inside


def test_an_empty_library_gets_a_site_that_says_so(tmp_path):
    r = invoke(tmp_path / "kb.db", "report", "--html", str(tmp_path / "site"))
    assert r.exit_code == 0, r.output
    index = (tmp_path / "site" / "index.html").read_text()
    assert "holds no skills yet" in index and "lifelong train" in index
    assert (tmp_path / "site" / "tasks" / "C1.html").exists()  # built-in tasks have pages, marked as such
    assert "built in, not stored yet" in index


def test_a_rerun_replaces_the_site_whole_and_a_skill_keeps_its_address(tmp_path):
    db = tmp_path / "kb.db"
    lib = small_library(db, ("p1", "p3"), Budget(1, 64))
    site = tmp_path / "site"
    write_site(lib, site, trajectories=False)
    (site / "tasks" / "stale.html").write_text("from a library long gone")
    first = (site / "skills" / "1.html").read_text()
    lib.compose("C1", method="1", executor="inline")
    done = write_site(lib, site, trajectories=False)
    assert not (site / "tasks" / "stale.html").exists() and (site / MARKER).is_file()
    assert done.skills == 3 and (site / "skills" / "3.html").exists()
    assert "skill 1" in first and 'href="../skills/3.html"' in (site / "skills" / "1.html").read_text()  # made into
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".site.")]  # no half-written folder left


def test_the_bootstrap_interval_of_a_known_case():
    # every trial has the same skill, scratch and random rewards: the normalized score is exactly 0.5 and every
    # resample agrees
    assert bootstrap_normalized([5.0] * 4, [10.0] * 4, [0.0] * 4) == (0.5, 0.5)
    # a skill as good as scratch on every trial, whatever the spread: 1 exactly
    scratch = [3.0, 8.0, 12.0, 20.0]
    assert bootstrap_normalized(scratch, scratch, [0.0, 1.0, 2.0, 1.0]) == (1.0, 1.0)
    # spread trials: the interval holds the point estimate, and narrows with more trials
    rng = np.random.default_rng(1)
    wide = [rng.normal(m, 2.0, 5) for m in (5, 10, 0)]
    narrow = [rng.normal(m, 2.0, 80) for m in (5, 10, 0)]
    (lo_w, hi_w), (lo_n, hi_n) = bootstrap_normalized(*wide), bootstrap_normalized(*narrow)
    point = (narrow[0].mean() - narrow[2].mean()) / (narrow[1].mean() - narrow[2].mean())
    assert lo_n < point < hi_n and hi_n - lo_n < hi_w - lo_w
    assert 0.35 < lo_n and hi_n < 0.65
    assert bootstrap_normalized([1.0], [2.0], [0.0]) is None  # one trial: no interval
    assert bootstrap_normalized([1.0, 2.0], [2.0, 3.0], [0.0]) is None  # not the same trials


def test_names_become_safe_distinct_file_names():
    assert slug("C1") == "C1" and slug("p1-open.v2") == "p1-open.v2"
    assert slug("a/b") != slug("a_b") and "/" not in slug("a/b") and slug("..") != ".."


def test_the_svg_escapes_its_labels_and_draws_an_edge_per_link():
    chart = line_chart([Series("<b>&", [1.0, 2.0, 3.0], "../skills/1.html"), Series("one", [5.0])], "episode",
                       "reward")
    assert "<b>" not in chart and "&lt;b&gt;&amp;" in chart and chart.count("<polyline") == 2
    graph = lineage_graph([Node(1, "p1 v1", "trained", "a.html"), Node(2, "p3 v1", "trained", "b.html"),
                           Node(3, "C1 v1", "composed", "c.html", True)],
                          [Edge(3, 1, "constituent"), Edge(3, 2, "constituent")])
    assert graph.count('class="edge"') == 2 and graph.count('class="node') == 3
    assert line_chart([], "x", "y").startswith("<p")


def test_a_skill_page_links_the_training_log_its_run_wrote(tmp_path):
    db, logs = tmp_path / "kb.db", tmp_path / "logs"
    assert invoke(db, "train", "p1", "--episodes", "1", "--steps", "64", "--log-dir", str(logs)).exit_code == 0
    r = invoke(db, "report", "--html", str(tmp_path / "site"), "--logs", str(logs), "--no-trajectories")
    assert r.exit_code == 0, r.output
    page = (tmp_path / "site" / "skills" / "1.html").read_text()
    href = page.split('training log</th><td><a href="')[1].split('"')[0]
    assert (tmp_path / "site" / "skills" / href).resolve().parent == logs.resolve() and href.endswith("/")
    assert invoke(db, "report", "--logs", str(logs)).exit_code == 2  # an option of --html only


def test_an_experiment_result_with_nan_is_kept_on_every_back_end(database_url):
    from lifelong import Library

    with Library(database_url) as lib:  # PostgreSQL's JSON holds no NaN: it is kept as null
        lib.store.save_experiment("stream-x", {"experiment": "stream", "ratio": float("nan"), "rows": [1.5]})
        lib.store.save_experiment("stream-x", {"experiment": "stream", "ratio": 2.0, "rows": [float("inf")]})
        (kept,) = lib.store.contents().experiments  # a rerun of the same one replaces it
        assert kept.result == {"experiment": "stream", "ratio": 2.0, "rows": [None]}
