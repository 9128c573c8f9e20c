"""Discrete data sets: one small-integer code per cell plus the level labels of each column.

Every algorithm in :mod:`bn` works on codes (0 .. r-1 for a column with r levels), never on
labels, so counting is a matter of ``np.bincount``. Declared levels that never occur are
kept: they change the degrees of freedom of the x2 test exactly as in bnlearn, where a
factor keeps its unused levels. Columns are stored separately and contiguously because
every hot loop reads whole columns.

Rows are counted from 1 in every message (row 1 is the first row of data, the line after a CSV
file's header), as everywhere in the project.
"""

from __future__ import annotations

import os
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np

from bn.errors import DataError

__all__ = ["DiscreteData", "read_csv"]


def _code_dtype(n_levels: int) -> np.dtype:
    if n_levels <= np.iinfo(np.uint8).max:
        return np.dtype(np.uint8)
    if n_levels <= np.iinfo(np.uint16).max:
        return np.dtype(np.uint16)
    return np.dtype(np.int32)


def _check_levels(name: str, labels: Sequence) -> tuple[str, ...]:
    if isinstance(labels, str) or not isinstance(labels, Iterable):
        msg = f"levels of column {name!r} must be a sequence of labels, got {labels!r}"
        raise DataError(msg)
    out = tuple(str(v) for v in labels)
    if len(out) < 2:
        msg = f"column {name!r} has {len(out)} level(s) {list(out)}; at least 2 are needed"
        raise DataError(msg)
    if len(set(out)) != len(out):
        dup = sorted(v for v, k in Counter(out).items() if k > 1)
        msg = f"column {name!r} has duplicate level labels {dup}"
        raise DataError(msg)
    return out


def _check_codes(name: str, values: np.ndarray, n_levels: int) -> np.ndarray:
    values = np.asarray(values)
    if values.ndim != 1:
        msg = f"column {name!r}: expected a 1-D array of codes, got shape {values.shape}"
        raise DataError(msg)
    if values.dtype.kind == "f":
        bad = np.isnan(values)
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            msg = f"column {name!r} has {int(bad.sum())} missing value(s) (first at row {row + 1})"
            raise DataError(msg)
        if not np.all(values == np.round(values)):
            row = int(np.flatnonzero(values != np.round(values))[0])
            msg = f"column {name!r}: code {values[row]!r} at row {row + 1} is not an integer"
            raise DataError(msg)
    elif values.dtype.kind not in "iub":
        msg = f"column {name!r}: expected integer codes, got dtype {values.dtype}"
        raise DataError(msg)
    if values.size:
        lo, hi = values.min(), values.max()
        if lo < 0 or hi >= n_levels:
            bad_value = lo if lo < 0 else hi
            row = int(np.flatnonzero(values == bad_value)[0])
            msg = (
                f"column {name!r}: code {int(bad_value)} at row {row + 1} is outside its "
                f"{n_levels} levels (expected 0 .. {n_levels - 1})"
            )
            raise DataError(msg)
    return np.ascontiguousarray(values, dtype=_code_dtype(n_levels))


def _levels_mapping(levels) -> dict[str, Sequence[str]]:
    """Declared levels as column -> labels; anything else a one-line :class:`DataError`."""
    if levels is None:
        return {}
    if not isinstance(levels, Mapping):
        msg = (
            "levels must map each column to its labels, e.g. {'A': ['a', 'b']}, got a "
            f"{type(levels).__name__}"
        )
        raise DataError(msg)
    out = {}
    for name, labels in levels.items():
        if isinstance(labels, str) or not isinstance(labels, Sequence | tuple | list):
            msg = f"levels of {name!r} must be a list of labels, got {labels!r}"
            raise DataError(msg)
        out[name] = labels
    return out


class DiscreteData:
    """A discrete data set: ``n_rows`` observations of ``n_cols`` categorical variables.

    Parameters
    ----------
    codes
        Integer array of shape ``(n_rows, n_cols)``; column ``j`` holds codes
        ``0 .. len(levels[names[j]]) - 1``.
    levels
        Mapping ``name -> labels`` in column order; code ``i`` means ``labels[i]``.
        Labels that never occur are kept.

    Raises
    ------
    DataError
        On a column with fewer than two levels, a missing value, a non-integer code or a
        code outside its column's levels.
    """

    __slots__ = ("_columns", "_index", "_levels", "_names")

    def __init__(self, codes: np.ndarray, levels: Mapping[str, Sequence[str]]) -> None:
        codes = np.asarray(codes)
        if codes.ndim != 2:
            msg = f"codes must be a 2-D array (rows, columns), got shape {codes.shape}"
            raise DataError(msg)
        if not isinstance(levels, Mapping):
            msg = f"levels must be a mapping name -> labels, got {type(levels).__name__}"
            raise DataError(msg)
        names = tuple(str(n) for n in levels)
        if len(names) != codes.shape[1]:
            msg = f"codes have {codes.shape[1]} columns but levels name {len(names)}: {list(names)}"
            raise DataError(msg)
        lv = {n: _check_levels(n, levels[k]) for n, k in zip(names, levels, strict=True)}
        cols = [_check_codes(n, codes[:, j], len(lv[n])) for j, n in enumerate(names)]
        self._init(names, lv, cols)

    def _init(self, names, levels, columns) -> None:
        self._names = tuple(names)
        self._levels = dict(levels)
        self._columns = list(columns)
        self._index = {n: i for i, n in enumerate(self._names)}

    @classmethod
    def from_columns(
        cls, columns: Mapping[str, np.ndarray], levels: Mapping[str, Sequence[str]]
    ) -> DiscreteData:
        """Build from one 1-D code array per column (no 2-D copy); columns in ``levels`` order."""
        names = tuple(str(n) for n in levels)
        missing = [n for n in names if n not in columns]
        if missing:
            msg = f"no codes given for column(s) {missing}"
            raise DataError(msg)
        lv = {n: _check_levels(n, levels[n]) for n in names}
        cols = [_check_codes(n, columns[n], len(lv[n])) for n in names]
        lengths = {len(c) for c in cols}
        if len(lengths) > 1:
            msg = f"columns have different lengths {sorted(lengths)}"
            raise DataError(msg)
        self = cls.__new__(cls)
        self._init(names, lv, cols)
        return self

    @classmethod
    def from_frame(cls, frame, levels: Mapping[str, Sequence[str]] | None = None) -> DiscreteData:
        """Build from a pandas DataFrame of categorical, integer or string columns.

        * categorical columns keep their categories (unused ones included) as levels;
        * integer columns with declared ``levels[name]`` are codes into those labels;
        * other columns (integers without declared levels, strings) are labels: the levels
          are ``levels[name]`` when given, otherwise the sorted distinct values (as R's
          ``factor`` does).
        """
        import pandas as pd

        if not isinstance(frame, pd.DataFrame):
            msg = f"from_frame needs a pandas DataFrame, got {type(frame).__name__}"
            raise DataError(msg)
        levels = _levels_mapping(levels)
        dup = frame.columns[frame.columns.duplicated()]
        if len(dup):
            msg = f"the frame names column {str(dup[0])!r} more than once; columns must be unique"
            raise DataError(msg)
        unknown = [n for n in levels if n not in frame.columns]
        if unknown:
            msg = f"levels given for column(s) {unknown} not in the frame {list(frame.columns)}"
            raise DataError(msg)
        out_levels: dict[str, tuple[str, ...]] = {}
        cols: dict[str, np.ndarray] = {}
        for name in frame.columns:
            key = str(name)
            s = frame[name]
            if isinstance(s.dtype, pd.CategoricalDtype):
                cats = [str(c) for c in s.cat.categories]
                codes = s.cat.codes.to_numpy()
                if (codes < 0).any():
                    row = int(np.flatnonzero(codes < 0)[0])
                    msg = (
                        f"column {key!r} has {int((codes < 0).sum())} missing value(s) (first "
                        f"at row {row + 1})"
                    )
                    raise DataError(msg)
                if key in levels:
                    want = _check_levels(key, levels[key])
                    pos = {lab: i for i, lab in enumerate(want)}
                    extra = [c for c in cats if c not in pos]
                    if extra:
                        msg = (
                            f"column {key!r}: categories {extra} are not among the declared "
                            f"levels {list(want)}"
                        )
                        raise DataError(msg)
                    codes = np.array([pos[c] for c in cats], dtype=np.int64)[codes]
                    cats = list(want)
                out_levels[key], cols[key] = tuple(cats), codes
            elif s.dtype.kind in "iu" and key in levels:
                out_levels[key], cols[key] = tuple(levels[key]), s.to_numpy()
            elif s.dtype.kind == "f" and key in levels:
                out_levels[key], cols[key] = tuple(levels[key]), s.to_numpy()
            else:
                if s.isna().any():
                    row = int(np.flatnonzero(s.isna().to_numpy())[0])
                    msg = (
                        f"column {key!r} has {int(s.isna().sum())} missing value(s) (first at "
                        f"row {row + 1})"
                    )
                    raise DataError(msg)
                labels = s.astype(str).to_numpy()
                if key in levels:
                    want = _check_levels(key, levels[key])
                else:
                    if s.dtype.kind in "iu":
                        want = tuple(str(v) for v in np.unique(s.to_numpy()))
                    else:
                        want = tuple(sorted(set(labels.tolist())))
                uniq, inv = np.unique(labels, return_inverse=True)
                pos = {lab: i for i, lab in enumerate(want)}
                extra = [u for u in uniq.tolist() if u not in pos]
                if extra:
                    msg = (
                        f"column {key!r}: value(s) {extra[:5]} are not among the levels "
                        f"{list(want)}"
                    )
                    raise DataError(msg)
                mapping = np.array([pos[u] for u in uniq.tolist()], dtype=np.int64)
                out_levels[key], cols[key] = want, mapping[inv.reshape(-1)]
        return cls.from_columns(cols, out_levels)

    # ------------------------------------------------------------------ access
    @property
    def names(self) -> tuple[str, ...]:
        """Column names, in column order."""
        return self._names

    @property
    def n_rows(self) -> int:
        return len(self._columns[0]) if self._columns else 0

    @property
    def n_cols(self) -> int:
        return len(self._names)

    def __len__(self) -> int:
        return self.n_rows

    def __repr__(self) -> str:
        return f"DiscreteData({self.n_rows} rows x {self.n_cols} columns: {list(self._names)})"

    def index(self, name: str) -> int:
        """Column position of ``name``; :class:`DataError` for an unknown name."""
        try:
            return self._index[name]
        except (KeyError, TypeError):
            msg = f"unknown variable {name!r}; known: {list(self._names)}"
            raise DataError(msg) from None

    def levels(self, name: str) -> tuple[str, ...]:
        """Labels of column ``name``; code ``i`` means ``levels(name)[i]``."""
        return self._levels[self._names[self.index(name)]]

    @property
    def all_levels(self) -> dict[str, tuple[str, ...]]:
        """``{name: labels}`` for every column, in column order."""
        return dict(self._levels)

    def n_levels(self, name: str) -> int:
        return len(self.levels(name))

    @property
    def cardinalities(self) -> np.ndarray:
        """Number of declared levels of each column, shape ``(n_cols,)``."""
        return np.array([len(self._levels[n]) for n in self._names], dtype=np.int64)

    def column(self, name: str | int) -> np.ndarray:
        """Codes of one column (read-only view), shape ``(n_rows,)``."""
        j = name if isinstance(name, int | np.integer) else self.index(name)
        col = self._columns[int(j)].view()
        col.flags.writeable = False
        return col

    @property
    def codes(self) -> np.ndarray:
        """All codes as a new array of shape ``(n_rows, n_cols)``."""
        dtype = np.result_type(*[c.dtype for c in self._columns])
        return np.stack(self._columns, axis=1).astype(dtype, copy=False)

    def labels(self, name: str) -> np.ndarray:
        """Labels of one column as an object array, shape ``(n_rows,)``."""
        lab = np.array(self.levels(name), dtype=object)
        return lab[self.column(name)]

    def to_frame(self):
        """A pandas DataFrame of categorical columns (declared levels kept)."""
        import pandas as pd

        return pd.DataFrame(
            {
                n: pd.Categorical.from_codes(c.astype(np.int64), categories=list(self._levels[n]))
                for n, c in zip(self._names, self._columns, strict=True)
            }
        )

    def select(self, names: Sequence[str]) -> DiscreteData:
        """A data set with only the named columns, in the given order (no copy of codes)."""
        idx = [self.index(n) for n in names]
        out = DiscreteData.__new__(DiscreteData)
        out._init(
            [self._names[i] for i in idx],
            {self._names[i]: self._levels[self._names[i]] for i in idx},
            [self._columns[i] for i in idx],
        )
        return out

    def head(self, n_rows: int) -> DiscreteData:
        """The first ``n_rows`` rows (views, no copy)."""
        out = DiscreteData.__new__(DiscreteData)
        out._init(self._names, self._levels, [c[:n_rows] for c in self._columns])
        return out


def read_csv(
    path: str | os.PathLike,
    levels: Mapping[str, Sequence[str]] | None = None,
    *,
    codes: bool = False,
) -> DiscreteData:
    """Read a CSV file (plain or compressed, by extension) with a header row.

    A discrete label is the text in the file: ``01`` and ``1``, ``TRUE`` and ``True``,
    ``1.50`` and ``1.5`` are different labels (no type inference), and an empty cell is a
    missing value (refused).

    Parameters
    ----------
    path
        The CSV file.
    levels
        ``name -> labels`` of some columns (their order is the codes'); the other columns'
        levels are their sorted distinct values.
    codes
        The columns with declared ``levels`` hold codes ``0 .. r - 1`` (whole numbers) into
        those labels, as the reference files ``*.codes.csv.gz`` do; otherwise every column
        holds labels.

    Returns
    -------
    DiscreteData
        The data set.

    Raises
    ------
    DataError
        On a malformed file, a missing value, a label outside the declared levels or a code
        that is not a whole number in range, naming the file, the column and the row.

    Examples
    --------
    >>> import pathlib, shutil, tempfile
    >>> f = pathlib.Path(tempfile.mkdtemp()) / "d.csv"
    >>> _ = f.write_text("A,B\\n01,TRUE\\n1,FALSE\\n")
    >>> read_csv(f).levels("A"), read_csv(f).levels("B")
    (('01', '1'), ('FALSE', 'TRUE'))
    >>> shutil.rmtree(f.parent)
    """
    from stackfix.csvfile import read_csv as read_table

    levels = _levels_mapping(levels)
    p = Path(path)
    frame = read_table(p, "data file", DataError, text=True)
    try:
        for name in frame.columns:
            empty = (frame[name] == "").to_numpy()
            if empty.any():
                row = int(np.flatnonzero(empty)[0])
                msg = (
                    f"column {name!r} has {int(empty.sum())} missing value(s) (first at row "
                    f"{row + 1})"
                )
                raise DataError(msg)
        if codes:
            for name in levels or {}:
                if name in frame.columns:
                    frame[name] = _codes_of_text(str(name), frame[name])
        return DiscreteData.from_frame(frame, levels)
    except DataError as exc:
        msg = f"{str(p)!r}: {exc}"
        raise DataError(msg) from exc


def _codes_of_text(name: str, column) -> np.ndarray:
    """A text column of whole-number codes as int64 codes (range checked later)."""
    text = column.to_numpy(dtype=object)
    ok = np.array([t.isascii() and t.isdigit() for t in text], dtype=bool)
    if not ok.all():
        row = int(np.flatnonzero(~ok)[0])
        msg = f"column {name!r}: code {text[row]!r} at row {row + 1} is not a whole number"
        raise DataError(msg)
    return np.array([int(t) for t in text], dtype=np.int64)
