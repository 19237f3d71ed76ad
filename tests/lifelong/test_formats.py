"""docs/formats.md is generated from the models that read each file; it must say what they say."""

from pathlib import Path

from lifelong.tools.formats import render

ROOT = Path(__file__).resolve().parents[2]


def test_docs_formats_md_is_the_models():
    assert (ROOT / "docs" / "formats.md").read_text() == render(), (
        "docs/formats.md drifted from the models: run `python -m lifelong.tools.formats docs/formats.md`")


def test_every_key_of_every_file_says_what_it_is():
    rows = [line for line in render().splitlines() if line.startswith("| `")]
    assert len(rows) > 60
    assert not [r for r in rows if r.rstrip().endswith("|  |")], "a key without a docstring in its model"
