"""The README's Python examples run as written (in a scratch folder holding the files they
name: the bundled ALARM data, the committed models and the E2 paper model's binary table)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BLOCKS = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), flags=re.S)


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    import search

    d = tmp_path_factory.mktemp("readme")
    for name in ("alarm.codes.csv.gz", "alarm.levels.json"):
        (d / name).write_bytes((ROOT / "tests/bn/data" / name).read_bytes())
    (d / "benchmarks").symlink_to(ROOT / "benchmarks")
    model = search.load_model(ROOT / "benchmarks/results/models/e2_paper_3stack.json")
    search.build_table(model).save(d / "e2-table", fmt="binary")
    return d


def test_the_readme_has_python_examples():
    assert len(BLOCKS) >= 3


@pytest.mark.parametrize("code", BLOCKS, ids=[f"block{i + 1}" for i in range(len(BLOCKS))])
def test_every_python_block_of_the_readme_runs(code, scratch, monkeypatch):
    monkeypatch.chdir(scratch)
    exec(compile(code, "README.md", "exec"), {"__name__": "readme"})  # noqa: S102 - our own text


def test_the_readmes_explain_quote_is_what_the_committed_model_says():
    """The quoted explanation is the committed tower model's, word for word (whitespace
    aside), for the plan of the README's Python example."""
    from typer.testing import CliRunner

    from search.cli import app

    text = (ROOT / "README.md").read_text(encoding="utf-8")
    quote = re.search(r'`stackfix explain` says which level and\s+what to move: "([^"]+)"', text)
    assert quote, "the README no longer quotes stackfix explain"
    plan = ["xOff_1=0.02", "yOff_1=0", "dropOff_1=0.01", "xOff_2=0.015", "yOff_2=0",
            "dropOff_2=0.01", "xOff_3=0", "yOff_3=0", "dropOff_3=0.01"]  # fmt: skip
    r = CliRunner().invoke(app, ["explain", "benchmarks/results/models/e2_3stack.json", *plan])
    assert r.exit_code == 0, r.output
    assert " ".join(quote[1].split()) == " ".join(r.output.split())
