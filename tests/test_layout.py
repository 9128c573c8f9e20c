"""The layout tells the architecture: search's modules and functions stay small enough to read
(no module over 600 lines, no function over 80 lines of code), every test file is named
``tests/<package>/test_<package>_<area>.py``, and tests share helpers through ``helpers``
modules, never by importing another test file."""

from __future__ import annotations

import ast
import io
import re
import tokenize
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SEARCH = sorted((ROOT / "search").rglob("*.py"))


def _code(source: str) -> set[int]:
    """The lines of ``source`` that hold a token of code (not blank, not only a comment)."""
    skip = (tokenize.COMMENT, tokenize.NL, tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT,
            tokenize.ENDMARKER)  # fmt: skip
    return {
        n
        for tok in tokenize.generate_tokens(io.StringIO(source).readline)
        if tok.type not in skip
        for n in range(tok.start[0], tok.end[0] + 1)
    }


def _body_lines(node: ast.FunctionDef | ast.AsyncFunctionDef, code: set[int]) -> int:
    """Lines of code of ``node``'s body, its docstring left out (the signature, where a
    command declares its options, is not counted)."""
    body = node.body
    if isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
        body = body[1:] or body
    return len(code & set(range(body[0].lineno, node.end_lineno + 1)))


def test_no_module_of_search_is_over_600_lines():
    long = {
        str(p.relative_to(ROOT)): n for p in SEARCH if (n := len(p.read_text().splitlines())) > 600
    }
    assert long == {}


def test_no_function_of_search_is_over_80_lines_of_code():
    long = {}
    for p in SEARCH:
        source = p.read_text(encoding="utf-8")
        code = _code(source)
        for node in ast.walk(ast.parse(source)):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                n = _body_lines(node, code)
                if n > 80:
                    long[f"{p.relative_to(ROOT)}:{node.name}"] = n
    assert long == {}


def test_every_test_file_names_its_package():
    wrong = [
        str(p.relative_to(ROOT))
        for p in (ROOT / "tests").rglob("test_*.py")
        if p.parent != ROOT / "tests" and not p.name.startswith(f"test_{p.parent.name}_")
    ]
    assert wrong == []


def test_no_test_imports_another_test_file():
    imports = re.compile(r"^\s*(from|import)\s+tests(\.\w+)*\.test_\w+", re.MULTILINE)
    offenders = [
        str(p.relative_to(ROOT))
        for p in (ROOT / "tests").rglob("*.py")
        if imports.search(p.read_text(encoding="utf-8"))
    ]
    assert offenders == []
