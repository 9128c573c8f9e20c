"""CSV files read strictly: what a user's table says is what the program gets, or an error.

pandas' default reader quietly makes the first column the index when every row has one field
more than the header (so ``0.01,0.0,0.02,0.03`` under ``xOff_1,yOff_1,dropOff_1`` becomes
(0.0, 0.02, 0.03)), and renames a repeated column name to ``name.1``. Here a row whose field
count differs from the header's, a repeated or empty column name, and an empty file are
one-line errors naming the file. Plain or compressed files (``.gz``, ``.bz2``, ``.xz`` by
extension). pandas is imported when a file is read, not with this module.
"""

from __future__ import annotations

import bz2
import csv
import gzip
import lzma
import os
from pathlib import Path
from typing import Any

from stackfix.files import readable_size

__all__ = ["read_csv"]

_OPENERS = {".gz": gzip.open, ".bz2": bz2.open, ".xz": lzma.open}


def read_csv(
    path: str | os.PathLike, what: str, error: type[Exception], *, text: bool = False
) -> Any:
    """Read ``path`` as a pandas frame, raising ``error`` (one line) for a malformed table.

    Parameters
    ----------
    path
        The CSV file.
    what
        How the message names the file (``"params file"``, ``"data file"``, ...).
    error
        The domain error to raise (a :class:`stackfix.StackfixError` subclass).
    text
        Every cell as the text in the file (no type inference, no missing-value markers:
        an empty cell is ``""``), for tables of labels.

    Returns
    -------
    pandas.DataFrame
        The table.
    """
    import pandas as pd

    p = Path(path)
    name = f"{what} {str(p)!r}"
    if not p.is_file():
        msg = f"{name} does not exist" if not p.exists() else f"{name} is not a file"
        raise error(msg)
    readable_size(p, what, error)
    try:
        header = _header(p)
    except (OSError, UnicodeDecodeError, EOFError, csv.Error) as exc:
        msg = f"cannot read {name}: {_first_line(exc)}"
        raise error(msg) from None
    if header is None:
        msg = f"{name} is empty: expected a header row of column names"
        raise error(msg)
    blank = [i + 1 for i, h in enumerate(header) if not h.strip()]
    if blank:
        msg = f"{name}: column {blank[0]} of the header has no name"
        raise error(msg)
    repeated = sorted({h for h in header if header.count(h) > 1})
    if repeated:
        msg = f"{name}: column name(s) {repeated} appear more than once in the header"
        raise error(msg)
    try:
        # the pyarrow parser refuses a row whose field count is not the header's
        if text:
            return _read_text(p, header)
        return pd.read_csv(p, engine="pyarrow", compression="infer")
    except (ValueError, OSError, UnicodeDecodeError, EOFError, pd.errors.ParserError) as exc:
        msg = f"cannot read {name}: {_first_line(exc)}"
        raise error(msg) from None


def _read_text(path: Path, header: list[str]) -> Any:
    """Every cell as its text: Arrow's parser told each column is a string with no null
    markers (pandas' ``dtype=str`` converts after inferring, in some versions: ``01`` -> ``1``)."""
    import pyarrow as pa
    from pyarrow import csv as pcsv

    options = pcsv.ConvertOptions(
        column_types=dict.fromkeys(header, pa.string()),
        null_values=[],
        strings_can_be_null=False,
        quoted_strings_can_be_null=False,
    )
    return pcsv.read_csv(path, convert_options=options).to_pandas()


def _header(path: Path) -> list[str] | None:
    opener = _OPENERS.get(path.suffix, open)
    with opener(path, "rt", encoding="utf-8", newline="") as fh:
        return next(csv.reader(fh), None)


def _first_line(exc: BaseException) -> str:
    lines = str(exc).strip().splitlines()
    return lines[0] if lines else type(exc).__name__
