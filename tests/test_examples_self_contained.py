"""The Examples of search are examples a user can run anywhere: they import no test module and
read no file of the repository's results or data (a model they need is built in the example)."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = re.compile(r"^\s*(>>>|\.\.\.) (.*)$", re.MULTILINE)
FORBIDDEN = re.compile(r"\btests\.|benchmarks/|[\"']data/")


def test_no_example_of_search_reads_the_repository():
    offenders = [
        f"{p.relative_to(ROOT)}: {m.group(2).strip()}"
        for p in sorted((ROOT / "search").rglob("*.py"))
        for m in EXAMPLE.finditer(p.read_text(encoding="utf-8"))
        if FORBIDDEN.search(m.group(2))
    ]
    assert offenders == []
