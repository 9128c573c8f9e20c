"""The values a user gives, checked once at the edge: one rule for each kind, in every command.

* :func:`whole_numbers`: row labels (``sample``) are whole numbers in the int64 range, so a
  label written back out is the label read (``1e30`` or ``2^63`` would wrap to another one);
* :func:`outcomes`: an outcome (``onTop_i``) is 0, 1 or missing (``<NA>``: a simulation that
  went non-finite); any other value (``2``, ``0.5``, ``-1``, text) is refused, never counted as
  a failure or a success.

Rows are counted from 1 (row 1 is the first row of data). numpy and pandas are imported when
a column is checked, not with this module.
"""

from __future__ import annotations

from typing import Any

__all__ = ["format_p", "outcomes", "whole_numbers"]


def format_p(p) -> str:
    """A probability as a person reads it: three decimals, or two significant digits with
    their magnitude below 0.001 (a failure tool must not print 1.6e-09 as 0.000);
    ``undefined`` for None or NaN.

    Examples
    --------
    >>> format_p(0.8512), format_p(1.5629e-09), format_p(0.0), format_p(float("nan"))
    ('0.851', '1.6e-09', '0', 'undefined')
    """
    if p is None or p != p:
        return "undefined"
    if p == 0:
        return "0"
    return f"{p:.2g}" if abs(p) < 0.001 else f"{p:.3f}"


def whole_numbers(column: Any, name: str, source: str, error: type[Exception]) -> Any:
    """A column of whole numbers as int64, or ``error`` naming the first bad row.

    Parameters
    ----------
    column
        A pandas Series (or anything ``pandas.Series`` takes).
    name
        The column's name, for the message.
    source
        What holds the column (``"params file 'p.csv'"``), for the message.
    error
        The domain error to raise.

    Returns
    -------
    numpy.ndarray
        The values as int64.

    Examples
    --------
    >>> whole_numbers([7, 9.0], "sample", "plans", ValueError)
    array([7, 9])
    >>> whole_numbers([1e30], "sample", "plans", ValueError)
    Traceback (most recent call last):
    ...
    ValueError: plans: sample in row 1 is 1e+30; expected a whole number in [-2^63, 2^63)
    """
    import numpy as np
    import pandas as pd

    column = pd.Series(column)
    if pd.api.types.is_integer_dtype(column.dtype) and not column.isna().any():
        if column.dtype.kind != "u" or not (column.to_numpy() >= 2**63).any():
            return column.to_numpy(dtype=np.int64)
    values = pd.to_numeric(column, errors="coerce").to_numpy(dtype=np.float64, na_value=np.nan)
    with np.errstate(invalid="ignore"):
        bad = ~np.isfinite(values) | (values != np.floor(values)) | (np.abs(values) >= 2.0**63)
    if column.dtype.kind == "u":  # uint64 beyond int64 reads exactly, not through float
        bad |= column.to_numpy() >= 2**63
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        msg = (
            f"{source}: {name} in row {row + 1} is {_shown(column.iloc[row])}; expected a whole "
            "number in [-2^63, 2^63)"
        )
        raise error(msg)
    return values.astype(np.int64)


def outcomes(column: Any, name: str, source: str, error: type[Exception]) -> Any:
    """An outcome column as float64 1.0 / 0.0 / NaN (missing), or ``error`` naming the first
    value that is none of them.

    Parameters
    ----------
    column
        A pandas Series (nullable integers, floats, or text of numbers).
    name, source, error
        As :func:`whole_numbers`.

    Returns
    -------
    numpy.ndarray
        float64 values, NaN where the outcome is missing.

    Examples
    --------
    >>> outcomes([1, 0, None], "onTop_1", "data", ValueError)
    array([ 1.,  0., nan])
    >>> outcomes([1, 2], "onTop_1", "data", ValueError)
    Traceback (most recent call last):
    ...
    ValueError: data: onTop_1 in row 2 is 2; expected 0, 1 or missing
    """
    import numpy as np
    import pandas as pd

    column = pd.Series(column)
    values = np.array(
        pd.to_numeric(column, errors="coerce").to_numpy(dtype=np.float64, na_value=np.nan)
    )
    missing = column.isna().to_numpy()
    bad = ~missing & ~((values == 0) | (values == 1))
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        msg = (
            f"{source}: {name} in row {row + 1} is {_shown(column.iloc[row])}; expected 0, 1 "
            "or missing"
        )
        raise error(msg)
    values[missing] = np.nan
    return values


def _shown(value: Any) -> str:
    """A value as the message shows it: numpy scalars as the Python number they hold."""
    item = getattr(value, "item", None)
    return repr(item() if callable(item) else value)
