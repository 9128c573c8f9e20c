"""Model files: a versioned JSON schema of our own, and BIF for other tools.

JSON (``format = "bn.DiscreteBN"``, ``schema_version = 1``) holds the nodes, levels,
parents (their order fixes the CPT axes), CPTs as nested lists (parents..., node), the
imaginary sample size, an optional Discretizer and a free-form ``meta`` dict. Floats are
written with Python's shortest round-trip repr, so save/load is lossless.

BIF (the Interchange Format read by pgmpy, bnlearn's ``read.bif``, GeNIe, ...) carries
the structure, levels and CPTs. Each conditional table is written one parent
configuration per line, so there is no layout ambiguity.

Files are written atomically: to a temporary file in the same folder, then
``os.replace``. A damaged or foreign file raises :class:`ModelFileError` naming the file
and the problem.
"""

from __future__ import annotations

import itertools
import json
import os
import re
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from bn.errors import BNError, ModelFileError
from bn.model import DiscreteBN
from stackfix.files import atomic_write_text, read_json

__all__ = ["load", "read_bif", "save", "write_bif"]

FORMAT = "bn.DiscreteBN"
SCHEMA_VERSION = 1


def model_to_dict(model: DiscreteBN) -> dict[str, Any]:
    d = {
        "format": FORMAT,
        "schema_version": SCHEMA_VERSION,
        "nodes": list(model.column_order),
        "levels": {n: list(model.levels(n)) for n in model.column_order},
        "parents": {n: list(model.parents(n)) for n in model.column_order},
        "cpts": {n: model.cpt(n).tolist() for n in model.column_order},
        "iss": model.iss,
        "support": {
            n: model.support(n).tolist() for n in model.column_order if model.support(n) is not None
        },
        "discretizer": None if model.discretizer is None else model.discretizer.to_dict(),
        "meta": model.meta or {},
    }
    return d


def model_from_dict(d: Any, source: str = "<dict>") -> DiscreteBN:
    from bn.discretize import Discretizer

    def bad(problem: str) -> ModelFileError:
        return ModelFileError(f"{source}: {problem}")

    if not isinstance(d, dict):
        msg = f"expected a JSON object, found {type(d).__name__}"
        raise bad(msg)
    if d.get("format") != FORMAT:
        msg = f"not a bn model file (format {d.get('format')!r}, expected {FORMAT!r})"
        raise bad(msg)
    if d.get("schema_version") != SCHEMA_VERSION:
        msg = (
            f"unsupported schema_version {d.get('schema_version')!r}; this version reads "
            f"{SCHEMA_VERSION}"
        )
        raise bad(msg)
    for key in ("nodes", "levels", "parents", "cpts"):
        if key not in d:
            msg = f"missing field {key!r}"
            raise bad(msg)
    try:
        nodes = [str(n) for n in d["nodes"]]
        repeated = sorted(v for v, k in Counter(nodes).items() if k > 1)
        if repeated:
            msg = f"node(s) {repeated} are listed more than once"
            raise bad(msg)
        parents = {n: d["parents"][n] for n in nodes}
        levels = {n: d["levels"][n] for n in nodes}
        cpts = {n: np.array(d["cpts"][n], dtype=np.float64) for n in nodes}
        support = {
            str(n): np.asarray(v, dtype=np.int64) for n, v in (d.get("support") or {}).items()
        }
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        msg = f"malformed nodes/levels/parents/cpts ({type(exc).__name__}: {exc})"
        raise bad(msg) from exc
    disc = d.get("discretizer")
    try:
        discretizer = None if disc is None else Discretizer.from_dict(disc)
        meta = d.get("meta") or {}
        if not isinstance(meta, dict):
            msg = f"'meta' must be an object, found {type(meta).__name__}"
            raise bad(msg)
        return DiscreteBN(
            parents,
            levels,
            cpts,
            iss=d.get("iss"),
            discretizer=discretizer,
            meta=meta,
            support=support,
        )
    except ModelFileError:
        raise
    except BNError as exc:
        raise bad(str(exc)) from exc


def save(model: DiscreteBN, path: str | os.PathLike) -> None:
    """Write ``model`` as versioned JSON, atomically; :func:`load` reads it back losslessly.

    Parameters
    ----------
    model
        The network (with its discretizer, support and meta, if any).
    path
        The file to write.

    Examples
    --------
    >>> import tempfile
    >>> from bn.dag import parse_modelstring
    >>> from bn.data import read_csv
    >>> from bn.fit import fit
    >>> levels = dict.fromkeys("ASTLBEXD", ("no", "yes"))
    >>> data = read_csv("tests/bn/data/asia.codes.csv.gz", levels=levels, codes=True)
    >>> model = fit(parse_modelstring("[A][S][T|A][L|S][B|S][E|T:L][X|E][D|E:B]"), data)
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     save(model, tmp + "/asia.json")
    ...     load(tmp + "/asia.json").nodes == model.nodes
    True
    """
    text = json.dumps(model_to_dict(model), indent=1, allow_nan=False)
    atomic_write_text(path, text + "\n")


def load(path: str | os.PathLike) -> DiscreteBN:
    """Read a model written by :func:`save`.

    Parameters
    ----------
    path
        A model file.

    Returns
    -------
    DiscreteBN

    Raises
    ------
    ModelFileError
        For a missing, damaged or foreign file, naming it.

    Examples
    --------
    >>> import pathlib, shutil, tempfile
    >>> net = DiscreteBN({"a": (), "b": ("a",)}, {"a": ("0", "1"), "b": ("0", "1")},
    ...                  {"a": [0.5, 0.5], "b": [[0.9, 0.1], [0.2, 0.8]]})
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "net.json"
    >>> save(net, path)
    >>> load(path).nodes
    ('a', 'b')
    >>> shutil.rmtree(path.parent)
    """
    p = Path(path)
    return model_from_dict(read_json(p, "model file", ModelFileError), repr(str(p)))


# ---------------------------------------------------------------------------- BIF
_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.\-+]*$")


def _check_bif_name(kind: str, name: str, node: str | None = None) -> None:
    if not _NAME.match(name):
        where = f" of {node!r}" if node else ""
        msg = (
            f"{kind} {name!r}{where} cannot be written to BIF: names must match "
            f"{_NAME.pattern} (rename it, e.g. relabel interval levels)"
        )
        raise ModelFileError(msg)


def write_bif(model: DiscreteBN, path: str | os.PathLike, name: str = "bn") -> None:
    """Write ``model`` in BIF (atomically), the format pgmpy and bnlearn read.

    Parameters
    ----------
    model
        The network; its names and labels must be BIF identifiers.
    path
        The file to write.
    name
        The network's name in the file.

    Examples
    --------
    >>> import tempfile
    >>> model = read_bif("tests/bn/data/asia.pgmpy.bif")
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     write_bif(model, tmp + "/asia.bif")
    ...     sorted(read_bif(tmp + "/asia.bif").nodes) == sorted(model.nodes)
    True
    """
    _check_bif_name("network name", name)
    lines = [f"network {name} {{", "}"]
    for n in model.column_order:
        _check_bif_name("variable name", n)
        for lab in model.levels(n):
            _check_bif_name("level", lab, n)
        levels = ", ".join(model.levels(n))
        lines += [
            f"variable {n} {{",
            f"  type discrete [ {len(model.levels(n))} ] {{ {levels} }};",
            "}",
        ]
    for n in model.column_order:
        ps = model.parents(n)
        cpt = model.cpt(n)
        if not ps:
            lines += [
                f"probability ( {n} ) {{",
                "  table " + ", ".join(repr(float(v)) for v in cpt) + ";",
                "}",
            ]
            continue
        lines.append(f"probability ( {n} | {', '.join(ps)} ) {{")
        for cfg in itertools.product(*[range(len(model.levels(p))) for p in ps]):
            labs = ", ".join(model.levels(p)[k] for p, k in zip(ps, cfg, strict=True))
            lines.append(f"  ({labs}) " + ", ".join(repr(float(v)) for v in cpt[cfg]) + ";")
        lines.append("}")
    atomic_write_text(path, "\n".join(lines) + "\n")


_VAR = re.compile(r"variable\s+([^\s{]+)\s*\{(.*?)\}\s*(?=variable|probability|$)", re.S)
_TYPE = re.compile(r"type\s+discrete\s*\[\s*(\d+)\s*\]\s*\{([^}]*)\}\s*;", re.S)
_PROB = re.compile(r"probability\s*\(\s*([^)|]+?)\s*(?:\|\s*([^)]*?))?\s*\)\s*\{(.*?)\}", re.S)
_ROW = re.compile(r"\(([^)]*)\)\s*([^;]*);")
_TABLE = re.compile(r"table\s+([^;]*);")


def _floats(text: str, where: str) -> list[float]:
    try:
        return [float(v) for v in re.split(r"[\s,]+", text.strip()) if v]
    except ValueError as exc:
        msg = f"{where}: bad probability value ({exc})"
        raise ModelFileError(msg) from None


def read_bif(path: str | os.PathLike) -> DiscreteBN:
    """Read a discrete network from a BIF file (as written by us, pgmpy or bnlearn).

    Parameters
    ----------
    path
        A BIF file.

    Returns
    -------
    DiscreteBN

    Examples
    --------
    >>> model = read_bif("tests/bn/data/asia.pgmpy.bif")
    >>> len(model.nodes)
    8
    """
    p = Path(path)
    src = repr(str(p))
    try:
        text = p.read_text(encoding="utf-8", errors="strict")
    except FileNotFoundError:
        msg = f"{src}: BIF file does not exist"
        raise ModelFileError(msg) from None
    except (OSError, UnicodeDecodeError) as exc:
        msg = f"{src}: cannot read BIF file ({exc})"
        raise ModelFileError(msg) from exc
    text = re.sub(r"//[^\n]*", "", text)
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    if not re.search(r"\bnetwork\b", text):
        msg = f"{src}: not a BIF file (no 'network' block)"
        raise ModelFileError(msg)
    levels: dict[str, list[str]] = {}
    for m in _VAR.finditer(text):
        t = _TYPE.search(m.group(2))
        if t is None:
            msg = f"{src}: variable {m.group(1)!r} is not 'type discrete [ k ] {{ ... }}'"
            raise ModelFileError(msg)
        labs = [s.strip() for s in t.group(2).split(",") if s.strip()]
        if m.group(1) in levels:
            msg = f"{src}: variable {m.group(1)!r} is defined more than once"
            raise ModelFileError(msg)
        repeated = sorted(v for v, k in Counter(labs).items() if k > 1)
        if repeated:
            msg = f"{src}: variable {m.group(1)!r} lists the level(s) {repeated} more than once"
            raise ModelFileError(msg)
        if len(labs) != int(t.group(1)):
            msg = (
                f"{src}: variable {m.group(1)!r} declares {t.group(1)} levels but lists {len(labs)}"
            )
            raise ModelFileError(msg)
        levels[m.group(1)] = labs
    if not levels:
        msg = f"{src}: no variables found"
        raise ModelFileError(msg)
    parents: dict[str, list[str]] = {}
    cpts: dict[str, np.ndarray] = {}
    for m in _PROB.finditer(text):
        node = m.group(1).strip()
        ps = [s.strip() for s in (m.group(2) or "").split(",") if s.strip()]
        body = m.group(3)
        where = f"{src}: probability of {node!r}"
        if node in cpts:
            msg = f"{where} is defined more than once"
            raise ModelFileError(msg)
        if len(set(ps)) != len(ps):
            msg = f"{where} names a parent more than once: {ps}"
            raise ModelFileError(msg)
        if node not in levels or any(q not in levels for q in ps):
            msg = (
                f"{where} refers to undeclared variable(s) "
                f"{[v for v in [node, *ps] if v not in levels]}"
            )
            raise ModelFileError(msg)
        r = len(levels[node])
        shape = [len(levels[q]) for q in ps] + [r]
        table = _TABLE.search(body)
        if table is not None:
            vals = _floats(table.group(1), where)
            if len(vals) != int(np.prod(shape)):
                msg = f"{where}: table has {len(vals)} values, expected {int(np.prod(shape))}"
                raise ModelFileError(msg)
            # BIF 'table' lists the node fastest, then the parents with the last one
            # slowest... as R arrays do: reshape column-major, then move the node last.
            arr = np.array(vals).reshape([r, *shape[:-1]], order="F")
            arr = np.moveaxis(arr, 0, -1)
        else:
            arr = np.full(shape, np.nan)
            for row in _ROW.finditer(body):
                labs = [s.strip() for s in row.group(1).split(",")]
                if len(labs) != len(ps):
                    msg = (
                        f"{where}: row ({row.group(1)}) names {len(labs)} parent states, "
                        f"expected {len(ps)}"
                    )
                    raise ModelFileError(msg)
                try:
                    idx = tuple(levels[q].index(lab) for q, lab in zip(ps, labs, strict=True))
                except ValueError:
                    msg = f"{where}: row ({row.group(1)}) has a state not among the parents' levels"
                    raise ModelFileError(msg) from None
                if not np.isnan(arr[idx]).all():
                    msg = f"{where}: row ({row.group(1)}) is given more than once"
                    raise ModelFileError(msg)
                vals = _floats(row.group(2), where)
                if len(vals) != r:
                    msg = f"{where}: row ({row.group(1)}) has {len(vals)} values, expected {r}"
                    raise ModelFileError(msg)
                arr[idx] = vals
            if np.isnan(arr).any():
                msg = f"{where}: some parent configurations have no row"
                raise ModelFileError(msg)
        parents[node], cpts[node] = ps, arr
    missing = [v for v in levels if v not in cpts]
    if missing:
        msg = f"{src}: no probability block for {missing}"
        raise ModelFileError(msg)
    try:
        return DiscreteBN({v: parents[v] for v in levels}, levels, cpts)
    except BNError as exc:
        msg = f"{src}: {exc}"
        raise ModelFileError(msg) from exc
