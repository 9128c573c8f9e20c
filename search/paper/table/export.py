"""Export of a lookup table to other tools: CSV (any size) or row-wise JSON, one row per state
(functions of the table, :meth:`search.LookupTable.export` and :meth:`~search.LookupTable.rows`
call them)."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterator
from typing import TYPE_CHECKING

import numpy as np

from search.core.errors import InputError
from search.paper.table.formats import FORMAT, header
from stackfix.files import atomic_write, atomic_write_text

if TYPE_CHECKING:
    from search.paper.table.memory import LookupTable

__all__ = ["EXPORT_FORMATS", "JSON_ROWS_LIMIT", "export", "rows"]

#: The formats a table exports its rows to (:meth:`LookupTable.export`).
EXPORT_FORMATS = ("csv", "json")
JSON_ROWS_LIMIT = 1_000_000


def _write_csv(table: LookupTable, tmp: str) -> None:
    import pyarrow as pa
    import pyarrow.csv as pcsv

    writer = None
    try:
        for cols in _csv_chunks(table):
            batch = pa.table({k: pa.array(v, from_pandas=True) for k, v in cols.items()})
            if writer is None:
                writer = pcsv.CSVWriter(tmp, batch.schema)
            writer.write_table(batch)
    finally:
        if writer is not None:
            writer.close()


def rows(table: LookupTable) -> Iterator[dict]:
    """One dict per state of ``table``: its intervals, p, support, the solution's intervals, p and
    distance."""
    names = table.space.names
    for i in range(table.n_states):
        state = table.space.unflat(i)
        j = int(table.solution[i])
        sol = table.space.unflat(j)
        row: dict = {"state": i}
        row |= {
            n: table.space.labels[a][k] for a, (n, k) in enumerate(zip(names, state, strict=True))
        }
        row["p"] = _nan_none(table.p[i])
        row["support"] = _support_none(table.support[i])
        row |= {
            f"solution_{n}": table.space.labels[a][k]
            for a, (n, k) in enumerate(zip(names, sol, strict=True))
        }
        row["p_solution"] = _nan_none(table.p[j])
        row["distance"] = int(table.distance[i])
        row["reached"] = bool(table.reached[i])
        yield row


def export(table: LookupTable, path: str | os.PathLike, fmt: str) -> None:
    """Write the rows of ``table`` as CSV or as a JSON object (header fields + ``rows``),
    atomically.

    CSV is written in chunks of states (any size of table); row-wise JSON is for tables of
    at most ``JSON_ROWS_LIMIT`` states.
    """
    if fmt == "csv":
        atomic_write(path, lambda tmp: _write_csv(table, tmp))
    elif fmt == "json":
        if table.n_states > JSON_ROWS_LIMIT:
            msg = (
                f"a table of {table.n_states:,} states is too large for row-wise JSON "
                f"(at most {JSON_ROWS_LIMIT:,}); export it as CSV"
            )
            raise InputError(msg)
        head = header(table)
        head["format"] = FORMAT + ".rows"
        head["rows"] = list(rows(table))
        atomic_write_text(path, json.dumps(head, indent=None) + "\n")
    else:
        msg = f"unknown export format {fmt!r}; known: ['csv', 'json']"
        raise InputError(msg)


def _csv_chunks(table: LookupTable, chunk: int = 1 << 20):
    """The rows of :meth:`LookupTable.rows` as column arrays, ``chunk`` states at a time."""
    space = table.space
    labels = [np.asarray(lab, dtype=object) for lab in space.labels]
    p, sol = np.asarray(table.p), np.asarray(table.solution)
    for start in range(0, table.n_states, chunk):
        idx = np.arange(start, min(start + chunk, table.n_states))
        cols: dict[str, np.ndarray] = {"state": idx}
        state = np.unravel_index(idx, space.shape)
        j = sol[idx].astype(np.int64)
        target = np.unravel_index(j, space.shape)
        for a, n in enumerate(space.names):
            cols[n] = labels[a][state[a]]
        cols["p"] = p[idx]
        sup = np.asarray(table.support)[idx]
        cols["support"] = np.where(sup < 0, None, sup).astype(object)
        for a, n in enumerate(space.names):
            cols[f"solution_{n}"] = labels[a][target[a]]
        cols["p_solution"] = p[j]
        cols["distance"] = np.asarray(table.distance)[idx].astype(np.int64)
        cols["reached"] = np.asarray(table.reached)[idx].astype(np.int64)
        yield cols


def _nan_none(x) -> float | None:
    x = float(x)
    return None if math.isnan(x) else x


def _support_none(x) -> int | None:
    x = int(x)
    return None if x < 0 else x
