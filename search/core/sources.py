"""Opening the files a query can be answered from: a model file or a lookup table, by content.

Commands that take "a model or a table" look at the file itself, never at its name: a model is
a JSON file whose ``format`` is its kind's (:mod:`search.kinds`: ``bn.DiscreteBN`` with search
metadata for the paper's network, ``stackfix.balance-model`` for a balance model), a table is a
``stackfix.table`` file (JSON, or binary with its magic bytes: :mod:`search.paper.table`).
"""

from __future__ import annotations

import os
from pathlib import Path

from search import kinds
from search.core.errors import InputError
from stackfix.files import read_json, readable_size

__all__ = ["load_source", "open_source", "require_model"]


def load_source(path: str | os.PathLike):
    """The source in a model or table file, recognised by its content.

    Parameters
    ----------
    path
        A model file (``stackfix learn``) or a lookup table (``stackfix table build``, JSON or
        binary; a binary table's whole-file checksum is verified).

    Returns
    -------
    CorrectionModel, BalanceModel or LookupTable
        Each answers the query interface (:class:`search.core.query.Source`).

    Examples
    --------
    >>> import pathlib, shutil, tempfile
    >>> from search.paper.synthetic import E1_SIZES, random_model
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> random_model(1, E1_SIZES, seed=11).save(folder / "paper.json")
    >>> from search.balance.synthetic import physics_model
    >>> physics_model(1).save(folder / "ours.json")
    >>> load_source(folder / "paper.json").kind, load_source(folder / "ours.json").kind
    ('model', 'balance')
    >>> shutil.rmtree(folder)
    """
    tables = kinds.TABLES
    p = Path(path)
    readable_size(p, "file", InputError)  # a regular file of at most 2 GiB
    magic = tables.magic
    try:
        with open(p, "rb") as fh:
            binary = fh.read(len(magic)) == magic
    except OSError:
        binary = False  # read_json below names the problem
    if binary:
        return tables.table.load(p)
    d = read_json(p, "file", InputError)
    fmt = d.get("format") if isinstance(d, dict) else None
    if fmt == tables.format:
        return tables.table.from_json(d, repr(str(p)))
    kind = kinds.of_format(fmt)
    if kind is not None:
        return kind.load(d, repr(str(p)))
    msg = f"{str(p)!r} is neither a model nor a table file (format {fmt!r})"
    raise InputError(msg)


def open_source(path: str | os.PathLike, table: str | os.PathLike | None = None):
    """The source a query is answered from: the file at ``path``, or ``table`` in its place.

    Parameters
    ----------
    path
        A model or a table file (:func:`load_source`).
    table
        A lookup table to answer from instead of the model at ``path``; refused when it was
        built for another model, or when ``path`` is itself a table.

    Examples
    --------
    >>> import pathlib, shutil, tempfile
    >>> from search.paper.synthetic import E1_SIZES, random_model
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> random_model(1, E1_SIZES, seed=11).save(folder / "paper.json")
    >>> open_source(folder / "paper.json").goal.variable
    'onTop_1'
    >>> shutil.rmtree(folder)
    """
    src = load_source(path)
    return src if table is None else src.with_table(kinds.TABLES.table.load(table))


def require_model(path: str | os.PathLike, *, tables: bool = False):
    """The model in ``path``; a lookup table there is a one-line error naming the file, and so
    is a balance model when the command builds ``tables`` (it has none: it answers from the
    action itself).

    Examples
    --------
    >>> import pathlib, shutil, tempfile
    >>> from search.paper.synthetic import E1_SIZES, random_model
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> random_model(1, E1_SIZES, seed=11).save(folder / "paper.json")
    >>> require_model(folder / "paper.json").space.size
    75
    >>> shutil.rmtree(folder)
    """
    src = load_source(path)
    if src.kind == "table":
        msg = f"{str(path)!r} is a lookup table; this command needs a model file"
        raise InputError(msg)
    kind = kinds.of_source(src)
    if tables and not kind.tables:
        msg = (
            f"{str(path)!r} is a {kind.name} model: it needs no lookup table, it answers from the "
            "action itself (stackfix correct MODEL NAME=VALUE ...)"
        )
        raise InputError(msg)
    return src
