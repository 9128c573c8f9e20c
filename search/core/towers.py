"""Tower data checked at the edge: what learning, choosing and evaluating refuse alike.

A data set of towers (``xOff_i, yOff_i, dropOff_i, onTop_i`` per cube, an optional ``sample``)
is refused, with the rows named, when

* it has columns of cubes beyond the height it is read for (both kinds say the same);
* an offset lies outside :data:`PLAUSIBLE` (ten times the experiments' support: a value there
  is a damaged row or a unit mistake, and a learner would fit its edge to it): the message says
  when the values look like millimetres;
* a tower stands after a stage it fell at (``onTop_k = 1`` with ``onTop_{k-1} = 0``): the
  simulator never writes that (an unknown outcome, a stage that did not finish, is left alone);
* its ``sample`` column holds something other than whole numbers, or one ``sample`` names
  two rows.

Such rows are refused, not dropped: a data set is learned as it is or not at all. (A row whose
offset or outcome is *missing* is still dropped by the learners and counted in their report.)
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from stackfix.values import whole_numbers
from stackfix.variables import SUPPORT, cube_of, treatment_of

__all__ = ["PLAUSIBLE", "check_data_set", "check_towers", "numbers"]

#: Where an offset may lie (m): ten times the experiments' support (a drop is never negative).
PLAUSIBLE = {"xOff": (-0.3, 0.3), "yOff": (-0.3, 0.3), "dropOff": (0.0, 1.0)}


def _rows(frame: pd.DataFrame, mask: np.ndarray) -> str:
    """The first rows of ``mask`` by their ``sample`` (else their 1-based row), and a count."""
    idx = np.flatnonzero(mask)
    if "sample" in frame.columns:
        names = [f"sample {frame['sample'].iloc[i]}" for i in idx[:3]]
    else:
        names = [f"row {i + 1}" for i in idx[:3]]
    more = f" and {len(idx) - 3:,} more" if len(idx) > 3 else ""
    return ", ".join(names) + more


def check_towers(frame: pd.DataFrame, n_cubes: int, what: str, error: type[Exception]) -> None:
    """Refuse (``error``, one line naming rows) tower data that no simulator wrote.

    Parameters
    ----------
    frame
        The data set (columns of cubes 1..``n_cubes``; others of no cube are ignored).
    n_cubes
        The height it is read for.
    what
        How the message names the data ("data set", "the test data set").
    error
        The domain error to raise.

    Examples
    --------
    >>> from search.core.errors import ModelError
    >>> ok = pd.DataFrame({"xOff_1": [0.01, -0.02], "yOff_1": [0.0, 0.0],
    ...                    "dropOff_1": [0.01, 0.05], "onTop_1": [1, 0]})
    >>> check_towers(ok, 1, "data set", ModelError)
    >>> mm = ok.assign(xOff_1=[10.0, -20.0])
    >>> check_towers(mm, 1, "data set", ModelError)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    search.core.errors.ModelError: data set: xOff_1 = 10 at row 1, row 2 is outside [-0.3, 0.3] m...
    """
    taller = [str(c) for c in frame.columns if cube_of(str(c)) > n_cubes]
    if taller:
        msg = (
            f"{what} has columns of cubes beyond the experiment's {n_cubes} cube(s) "
            f"({', '.join(taller[:3])}{', ...' if len(taller) > 3 else ''}): learn it with the "
            "experiment of its towers, or select cube 1's columns for a one-cube model"
        )
        raise error(msg)
    for c in frame.columns:
        kind = treatment_of(str(c))
        if kind is None or cube_of(str(c)) > n_cubes:
            continue
        v = pd.to_numeric(frame[c], errors="coerce").to_numpy(dtype=np.float64, na_value=np.nan)
        lo, hi = PLAUSIBLE[kind]
        bad = np.isfinite(v) & ((v < lo) | (v > hi)) | np.isinf(v)
        if bad.any():
            first = v[np.flatnonzero(bad)[0]]
            slo, shi = SUPPORT[kind]
            finite = v[np.isfinite(v)]
            mm = finite.size and np.abs(finite).max() <= 1000 * max(abs(slo), abs(shi))
            unit = (
                f"; the values look like millimetres: give metres ([{slo:g}, {shi:g}] m)"
                if mm and np.abs(finite).max() > 10 * max(abs(slo), abs(shi))
                else ""
            )
            msg = (
                f"{what}: {c} = {first:g} at {_rows(frame, bad)} is outside [{lo:g}, {hi:g}] m "
                f"(ten times the support){unit}"
            )
            raise error(msg)
    outcomes = [
        pd.to_numeric(frame[f"onTop_{k}"], errors="coerce").to_numpy(na_value=np.nan)
        for k in range(1, n_cubes + 1)
        if f"onTop_{k}" in frame.columns
    ]
    for k in range(1, len(outcomes)):
        bad = (outcomes[k] == 1) & (outcomes[k - 1] == 0)  # an unknown stage is left alone
        if bad.any():
            msg = (
                f"{what}: onTop_{k + 1} = 1 after onTop_{k} = 0 at {_rows(frame, bad)}: a "
                "tower cannot stand after a stage it fell at"
            )
            raise error(msg)
    if "sample" in frame.columns:
        whole_numbers(frame["sample"], "sample", what, error)
        dup = frame["sample"].duplicated(keep=False).to_numpy()
        if dup.any():
            first = frame["sample"].iloc[np.flatnonzero(dup)[0]]
            msg = f"{what} holds sample {first} more than once; samples must be unique"
            raise error(msg)


def numbers(frame, column: str, error: type[Exception]) -> np.ndarray:
    """A column as float64 (missing values NaN); text that is not a number is ``error`` naming
    its row.

    Examples
    --------
    >>> from search.core.errors import ModelError
    >>> numbers(pd.DataFrame({"x": ["0.1", None]}), "x", ModelError)
    array([0.1, nan])
    """
    raw = frame[column]
    values = pd.to_numeric(raw, errors="coerce")
    text = values.isna() & raw.notna()
    if text.any():
        row = int(np.flatnonzero(text.to_numpy())[0])
        msg = f"column {column} in row {row + 1} is {raw.iloc[row]!r}; expected a number"
        raise error(msg)
    return values.to_numpy(dtype=np.float64, na_value=np.nan)


def check_data_set(frame, exp, error: type[Exception]) -> None:
    """A training data set of experiment ``exp`` (``mjxstack.experiments.experiment``): every
    column it needs, then :func:`check_towers`."""
    missing = [c for c in (*exp.treatments, *exp.outcomes) if c not in frame.columns]
    if missing:
        msg = f"data set lacks column(s) {missing} needed for experiment {exp.name!r}"
        raise error(msg)
    check_towers(frame, exp.n_cubes, "data set", error)
