"""One docstring style (numpydoc) in bn and search, and an Examples section, run as a doctest
with the suite, on every public function of their APIs."""

from __future__ import annotations

import inspect
import re
from pathlib import Path

import pytest

import bn
import search

ROOT = Path(__file__).resolve().parents[1]
PUBLIC = [
    (pkg.__name__, name, getattr(pkg, name))
    for pkg in (bn, search)
    for name in pkg.__all__
    if inspect.isfunction(getattr(pkg, name))
]


@pytest.mark.parametrize(("pkg", "name", "fn"), PUBLIC, ids=[f"{p}.{n}" for p, n, _ in PUBLIC])
def test_every_public_function_has_numpydoc_sections_and_examples(pkg, name, fn):
    doc = inspect.getdoc(fn) or ""
    assert "\nExamples\n--------\n>>> " in doc, f"{pkg}.{name} has no Examples section"
    takes = [p for p in inspect.signature(fn).parameters.values() if p.name != "self"]
    if takes:
        assert "\nParameters\n----------\n" in doc, f"{pkg}.{name} has no Parameters section"


def test_no_other_docstring_style_in_bn_and_search():
    google = re.compile(r"^\s+(Args|Arguments|Returns|Raises|Yields):\s*$", re.MULTILINE)
    offenders = [
        str(p.relative_to(ROOT))
        for d in ("bn", "search")
        for p in (ROOT / d).rglob("*.py")
        if google.search(p.read_text(encoding="utf-8"))
    ]
    assert offenders == []


def test_the_papers_are_cited_where_they_are_implemented():
    cited = {
        "bn/pc.py": "Colombo and M. H. Maathuis",
        "bn/fit.py": "Heckerman, D. Geiger\nand D. M. Chickering",
        "bn/inference.py": "M. Henrion",
    }
    for path, words in cited.items():
        text = " ".join((ROOT / path).read_text(encoding="utf-8").split())
        assert " ".join(words.split()) in text, path
