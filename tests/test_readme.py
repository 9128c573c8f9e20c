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
