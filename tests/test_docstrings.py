"""One docstring style (numpydoc) in bn, search and mjxstack, and an Examples section, run as a
doctest with the suite, on every public function of their APIs.

mjxstack's Examples simulate on the native MuJoCo backend only (a JAX/MJX compile takes tens of
seconds), a handful of towers each, writing only into temporary folders."""

from __future__ import annotations

import ast
import doctest
import inspect
import re
from pathlib import Path

import pytest

import bn
import mjxstack
import search

ROOT = Path(__file__).resolve().parents[1]
PUBLIC = [
    (pkg.__name__, name, getattr(pkg, name))
    for pkg in (bn, search, mjxstack)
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


def test_no_other_docstring_style_in_bn_search_and_mjxstack():
    google = re.compile(r"^\s+(Args|Arguments|Attributes|Returns|Raises|Yields):\s*$", re.MULTILINE)
    offenders = [
        str(p.relative_to(ROOT))
        for d in ("bn", "search", "mjxstack")
        for p in (ROOT / d).rglob("*.py")
        if google.search(p.read_text(encoding="utf-8"))
    ]
    assert offenders == []


def test_no_example_of_mjxstack_compiles_mjx_or_reads_the_repository():
    """A simulation in an Example runs natively (an MJX compile takes tens of seconds); only a
    call shown raising its error may leave the backend out. Read from the source: importing
    every module of mjxstack would load JAX."""
    call = re.compile(r"\b(re)?simulate\(")
    forbidden = re.compile(r"\btests\.|benchmarks/|[\"']data/|backend=[\"']mjx")
    parser = doctest.DocTestParser()
    offenders = []
    for path in sorted((ROOT / "mjxstack").rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        nodes = [tree] + [
            n
            for n in ast.walk(tree)
            if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef)
        ]
        for node in nodes:
            for ex in parser.get_examples(ast.get_docstring(node) or ""):
                native = 'backend="native"' in ex.source or ex.exc_msg is not None
                if forbidden.search(ex.source) or (call.search(ex.source) and not native):
                    offenders.append(f"{path.relative_to(ROOT)}: {ex.source.strip()}")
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
