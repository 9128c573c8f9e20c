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


def _module_name(path: Path, root: Path) -> str:
    parts = path.relative_to(root).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports(path: Path, package: str) -> set[str]:
    """Every module ``path`` imports when its code runs, at its top or inside a function (the
    imports of an ``if TYPE_CHECKING:`` block are for the type checker only)."""
    found: set[str] = set()

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*up, base] if base else up)
            found.add(base)
            found.update(f"{base}.{a.name}" for a in node.names)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(ast.parse(path.read_text(encoding="utf-8")))
    return found


def _cycles(paths: list[Path], root: Path = ROOT) -> list[list[str]]:
    """The import cycles among ``paths`` (modules under ``root``; strongly connected
    components of two or more modules), imports inside functions counted."""
    import networkx as nx

    modules = {_module_name(p, root): p for p in paths}
    graph = nx.DiGraph()
    for name, p in modules.items():
        package = name if p.name == "__init__.py" else name.rpartition(".")[0]
        graph.add_node(name)
        graph.add_edges_from((name, m) for m in _imports(p, package) if m in modules and m != name)
    return sorted(sorted(c) for c in nx.strongly_connected_components(graph) if len(c) > 1)


def test_no_import_cycle_in_search():
    assert _cycles(SEARCH) == []


def test_the_cycle_check_sees_imports_inside_functions(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from pkg import b\n")
    (pkg / "b.py").write_text("def f():\n    from pkg.a import x\n")
    (pkg / "c.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from pkg import a\n"
    )
    assert _cycles(sorted(pkg.glob("*.py")), tmp_path) == [["pkg.a", "pkg.b"]]


def _shared_modules() -> list[Path]:
    """The modules every kind of model is reached through: the command line, the query
    engine and what every kind shares, the closed loop."""
    return sorted(
        p for d in ("cli", "core", "evaluation") for p in (ROOT / "search" / d).rglob("*.py")
    )


def test_the_shared_modules_reach_a_kind_through_the_registry_only():
    found = {}
    for p in _shared_modules():
        name = _module_name(p, ROOT)
        package = name if p.name == "__init__.py" else name.rpartition(".")[0]
        kinds = sorted(
            m for m in _imports(p, package) if m.startswith(("search.paper", "search.balance"))
        )
        if kinds:
            found[str(p.relative_to(ROOT))] = kinds
    assert found == {}


def test_no_shared_module_asks_a_source_what_it_has():
    asks = []
    for p in _shared_modules():
        for node in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
            if (
                isinstance(node, ast.Call)
                and isinstance(node.func, ast.Name)
                and node.func.id in ("hasattr", "isinstance")
                and node.args
                and isinstance(node.args[0], ast.Name)
                and node.args[0].id in ("source", "src", "model", "table")
            ):
                asks.append(f"{p.relative_to(ROOT)}:{node.lineno}")
    assert asks == []


def test_each_limit_is_written_once():
    """The tower's limits live in stackfix/limits.py; every other module imports them."""
    where = {}
    for p in sorted(ROOT.glob("*/**/*.py")):
        if ".venv" in p.parts or p.parts[len(ROOT.parts)] == "tests":
            continue
        for node in ast.walk(ast.parse(p.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Assign):
                for t in node.targets:
                    if isinstance(t, ast.Name) and t.id in ("MAX_CUBES", "CUBE_SIZES", "SIZES"):
                        where.setdefault(t.id, []).append(str(p.relative_to(ROOT)))
    assert where == {"MAX_CUBES": ["stackfix/limits.py"], "CUBE_SIZES": ["stackfix/limits.py"]}


def test_a_public_name_of_search_is_written_once():
    import search

    tree = ast.parse((ROOT / "search" / "__init__.py").read_text(encoding="utf-8"))
    literal_all = [
        n
        for n in tree.body
        if isinstance(n, ast.Assign)
        and any(getattr(t, "id", None) == "__all__" for t in n.targets)
        and isinstance(n.value, ast.List)
    ]
    type_checking = [n for n in tree.body if isinstance(n, ast.If) and _is_type_checking(n.test)]
    assert literal_all == [] and type_checking == []
    assert search.__all__ == sorted(search.__all__) and len(search.__all__) > 80
    for name in search.__all__:
        assert getattr(search, name) is not None, name
