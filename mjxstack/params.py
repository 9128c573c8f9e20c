"""Given towers: a table of offsets to simulate, one tower per row.

The columns ``xOff_i, yOff_i, dropOff_i`` for i = 1..N (metres) are required; any other column
is ignored, except ``sample`` which, if present, labels the rows in the output. This is how
corrected actions proposed by ``stackfix`` are re-simulated, from a CSV/Parquet file
(:func:`read_params`) or from a frame in memory (:func:`params_from_frame`).
"""

from __future__ import annotations

import hashlib
import re
from pathlib import Path

import numpy as np
import pandas as pd

from mjxstack.errors import ParamsError
from mjxstack.experiments import MAX_CUBES
from mjxstack.sampling import BOUNDS
from stackfix.csvfile import read_csv
from stackfix.values import whole_numbers
from stackfix.variables import CUBE_TREATMENTS, treatment_names

__all__ = ["check_params", "params_from_frame", "params_sha256", "read_params"]


def read_params(path: str | Path, n_cubes: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Read and validate a parameter table (CSV, or Parquet by its ``.parquet`` suffix).

    The table is checked as by :func:`params_from_frame`; an unreadable file is an error
    naming it.

    Parameters
    ----------
    path : str or path-like
        A CSV file, or a Parquet file (by its ``.parquet`` suffix), of ``xOff_i, yOff_i,
        dropOff_i`` columns (i = 1..N, metres) and optionally ``sample``.
    n_cubes : int, optional
        Read the towers' first ``n_cubes`` cubes; default: as many as the columns name.

    Returns
    -------
    (params, sample) : tuple of numpy.ndarray
        (n, N, 3) float64 offsets ``xOff, yOff, dropOff`` in metres, and the (n,) int64 row
        labels: the ``sample`` column, else ``0..n-1``.

    Raises
    ------
    ParamsError
        For a missing or unreadable file, or a table :func:`params_from_frame` refuses.

    Examples
    --------
    >>> import shutil, tempfile
    >>> from pathlib import Path
    >>> path = Path(tempfile.mkdtemp()) / "plans.csv"
    >>> _ = path.write_text(
    ...     "sample,xOff_1,yOff_1,dropOff_1,xOff_2,yOff_2,dropOff_2\\n"
    ...     "4,0.0,0.0,0.01,0.002,-0.001,0.02\\n"
    ...     "9,0.01,-0.01,0.02,0.0,0.0,0.005\\n"
    ... )
    >>> params, sample = read_params(path)
    >>> params.shape, sample.tolist()
    ((2, 2, 3), [4, 9])
    >>> params[0].tolist()  # tower 0: cube 1, then cube 2
    [[0.0, 0.0, 0.01], [0.002, -0.001, 0.02]]
    >>> read_params(path, n_cubes=1)[0].shape
    (2, 1, 3)
    >>> shutil.rmtree(path.parent)
    """
    path = Path(path)
    if path.suffix != ".parquet":
        frame = read_csv(path, "params file", ParamsError)
        return params_from_frame(frame, n_cubes, f"params file {str(path)!r}")
    try:
        frame = pd.read_parquet(path)
    except FileNotFoundError:
        msg = f"params file {str(path)!r} does not exist"
        raise ParamsError(msg) from None
    except Exception as exc:
        msg = f"cannot read params file {str(path)!r}: {exc}"
        raise ParamsError(msg) from None
    return params_from_frame(frame, n_cubes, f"params file {str(path)!r}")


def params_from_frame(
    frame: pd.DataFrame, n_cubes: int | None = None, source: str = "params"
) -> tuple[np.ndarray, np.ndarray]:
    """``(params, sample)`` of a frame of ``xOff_i, yOff_i, dropOff_i`` (and ``sample``).

    Other columns are ignored. Every offset must be a finite number within its range
    (:data:`mjxstack.sampling.BOUNDS`: ``[-0.05, 0.05]`` m for ``xOff`` and ``yOff``,
    ``[0, 0.25]`` m for ``dropOff``), towers have at most :data:`mjxstack.experiments.MAX_CUBES`
    cubes, and ``sample`` labels are unique whole numbers.

    Parameters
    ----------
    frame : pandas.DataFrame
        One tower per row: ``xOff_i, yOff_i, dropOff_i`` for i = 1..N (metres) and
        optionally ``sample``.
    n_cubes : int, optional
        Take the towers' first ``n_cubes`` cubes; default: the highest ``i`` the columns name.
    source : str
        How error messages name the table.

    Returns
    -------
    (params, sample) : tuple of numpy.ndarray
        (n, N, 3) float64 offsets ``xOff, yOff, dropOff`` in metres, and the (n,) int64 row
        labels: the ``sample`` column, else ``0..n-1``.

    Raises
    ------
    ParamsError
        For a missing column, no rows, a value that is not a finite number within its range,
        or ``sample`` labels that are not unique whole numbers; the message names the column
        and row.

    Examples
    --------
    >>> import pandas as pd
    >>> frame = pd.DataFrame(
    ...     {
    ...         "sample": [7, 3],
    ...         "xOff_1": [0.0, 0.01],
    ...         "yOff_1": [0.0, -0.01],
    ...         "dropOff_1": [0.01, 0.02],
    ...         "note": ["centred", "off"],
    ...     }
    ... )
    >>> params, sample = params_from_frame(frame)
    >>> params.shape, params[1, 0].tolist(), sample.tolist()
    ((2, 1, 3), [0.01, -0.01, 0.02], [7, 3])
    >>> params_from_frame(frame.assign(xOff_1=[0.0, 0.2]), source="plans")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    mjxstack.errors.ParamsError: plans: xOff_1=0.2 in row 2 is not a finite number in its ...
    """
    cubes = sorted(
        {
            int(m.group(1))
            for c in frame.columns
            if (m := re.fullmatch(r"(?:xOff|yOff|dropOff)_(\d+)", str(c)))
        }
    )
    n = n_cubes if n_cubes is not None else (max(cubes) if cubes else 0)
    if n < 1:
        msg = f"{source}: no xOff_i/yOff_i/dropOff_i columns"
        raise ParamsError(msg)
    need = list(treatment_names(n))
    missing = [c for c in need if c not in frame.columns]
    if missing:
        msg = f"{source}: missing column(s) {missing}"
        raise ParamsError(msg)
    if len(frame) == 0:
        msg = f"{source} has no rows"
        raise ParamsError(msg)
    out = np.empty((len(frame), n, 3))
    for i in range(1, n + 1):
        for k, kind in enumerate(CUBE_TREATMENTS):
            col = f"{kind}_{i}"
            values = pd.to_numeric(frame[col], errors="coerce").to_numpy(dtype=np.float64)
            bad = ~np.isfinite(values)
            if bad.any():
                row = int(np.flatnonzero(bad)[0])
                msg = (
                    f"{source}: {col} in row {row + 1} is {frame[col].iloc[row]!r}; "
                    "expected a finite number"
                )
                raise ParamsError(msg)
            out[:, i - 1, k] = values
    labels = None
    if "sample" in frame.columns:
        labels = whole_numbers(frame["sample"], "sample", source, ParamsError)
    return check_params(out, labels, source)


def check_params(params, labels=None, source: str = "params") -> tuple[np.ndarray, np.ndarray]:
    """Validate (n, N, 3) offsets (finite, within :data:`mjxstack.sampling.BOUNDS`) and labels.

    Returns float64 params and int64 labels (``0..n-1`` when none are given).
    """
    params = np.asarray(params, dtype=np.float64)
    if params.ndim != 3 or params.shape[2] != 3 or params.shape[1] < 1 or len(params) == 0:
        msg = f"{source} of shape {params.shape}: expected (n >= 1, cubes >= 1, 3)"
        raise ParamsError(msg)
    if params.shape[1] > MAX_CUBES:
        msg = (
            f"{source}: towers of {params.shape[1]} cubes; at most {MAX_CUBES} are supported "
            "(taller towers of centred cubes lean and fall in this physics)"
        )
        raise ParamsError(msg)
    for k, kind in enumerate(CUBE_TREATMENTS):
        values = params[:, :, k]
        lo, hi = BOUNDS[kind]
        bad = ~np.isfinite(values) | (values < lo) | (values > hi)
        if bad.any():
            row, cube = (int(v) for v in np.argwhere(bad)[0])
            msg = (
                f"{source}: {kind}_{cube + 1}={float(values[row, cube])!r} in row {row + 1} "
                f"is not a finite number in its range [{lo}, {hi}] m"
            )
            raise ParamsError(msg)
    if labels is None:
        labels = np.arange(len(params), dtype=np.int64)
    labels = np.asarray(labels, dtype=np.int64)
    if labels.shape != (len(params),):
        msg = (
            f"{source}: {labels.shape[0] if labels.ndim else 0} sample labels for {len(params)} "
            "rows"
        )
        raise ParamsError(msg)
    _, first, counts = np.unique(labels, return_index=True, return_counts=True)
    if (counts > 1).any():
        dup = int(labels[first[np.flatnonzero(counts > 1)[0]]])
        msg = f"{source}: sample {dup} names more than one row; samples must be unique"
        raise ParamsError(msg)
    return params, labels


def params_sha256(params: np.ndarray, labels: np.ndarray) -> str:
    """SHA-256 of the towers' offsets and labels: the identity of a data set of given towers."""
    h = hashlib.sha256()
    h.update(np.asarray(params.shape, dtype="<i8").tobytes())
    h.update(np.ascontiguousarray(params, dtype="<f8").tobytes())
    h.update(np.ascontiguousarray(labels, dtype="<i8").tobytes())
    return h.hexdigest()
