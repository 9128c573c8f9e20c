"""Plain parameter tables: a CSV (or Parquet) of offsets to simulate, one tower per row.

The columns ``xOff_i, yOff_i, dropOff_i`` for i = 1..N (metres) are required; any other column
is ignored, except ``sample`` which, if present, labels the rows in the output.  This is how
corrected actions proposed by ``stackfix`` are re-simulated.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd

from mjxstack.errors import ParamsError
from mjxstack.sampling import BOUNDS, KINDS


def read_params(path: str | Path, n_cubes: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Read and validate a parameter table.

    Returns:
        ``(params, sample)``: (n, N, 3) offsets in metres and (n,) int64 row labels.
    """
    path = Path(path)
    try:
        frame = pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)
    except FileNotFoundError:
        msg = f"params file {str(path)!r} does not exist"
        raise ParamsError(msg) from None
    except Exception as exc:
        msg = f"cannot read params file {str(path)!r}: {exc}"
        raise ParamsError(msg) from None
    cubes = sorted({int(m.group(1)) for c in frame.columns
                    if (m := re.fullmatch(r"(?:xOff|yOff|dropOff)_(\d+)", str(c)))})
    n = n_cubes if n_cubes is not None else (max(cubes) if cubes else 0)
    if n < 1:
        msg = f"params file {str(path)!r}: no xOff_i/yOff_i/dropOff_i columns"
        raise ParamsError(msg)
    need = [f"{k}_{i}" for i in range(1, n + 1) for k in KINDS]
    missing = [c for c in need if c not in frame.columns]
    if missing:
        msg = f"params file {str(path)!r}: missing column(s) {missing}"
        raise ParamsError(msg)
    if len(frame) == 0:
        msg = f"params file {str(path)!r} has no rows"
        raise ParamsError(msg)
    out = np.empty((len(frame), n, 3))
    for i in range(1, n + 1):
        for k, kind in enumerate(KINDS):
            col = f"{kind}_{i}"
            values = pd.to_numeric(frame[col], errors="coerce").to_numpy(dtype=np.float64)
            bad = ~np.isfinite(values)
            if bad.any():
                row = int(np.flatnonzero(bad)[0])
                msg = (f"params file {str(path)!r}: {col} in row {row + 1} is "
                       f"{frame[col].iloc[row]!r}; expected a finite number")
                raise ParamsError(msg)
            lo, hi = BOUNDS[kind]
            out_of = (values < lo) | (values > hi)
            if out_of.any():
                row = int(np.flatnonzero(out_of)[0])
                msg = (f"params file {str(path)!r}: {col}={float(values[row])!r} in row {row + 1} is "
                       f"outside its range [{lo}, {hi}] m")
                raise ParamsError(msg)
            out[:, i - 1, k] = values
    if "sample" in frame.columns:
        sample = pd.to_numeric(frame["sample"], errors="coerce")
        if sample.isna().any():
            msg = f"params file {str(path)!r}: column 'sample' must hold integers"
            raise ParamsError(msg)
        labels = sample.to_numpy(dtype=np.int64)
    else:
        labels = np.arange(len(frame), dtype=np.int64)
    return out, labels
