"""Frames of actions in and out: numeric columns read with their rows named, many actions
corrected at once by any source (:func:`correct_frame`), and the one CSV writer."""

from __future__ import annotations

__all__ = ["correct_frame", "numeric_columns", "write_csv"]


def numeric_columns(frame, names, what: str = "") -> dict:
    """``{name: float64 array}`` of ``frame``'s columns ``names``; a missing column, no rows
    or a value that is not a finite number is an :class:`search.InputError` (naming the row
    and the column, after ``what``)."""
    import numpy as np
    import pandas as pd

    from search.core.errors import InputError

    head = f"{what} " if what else ""
    missing = [n for n in names if n not in frame.columns]
    if missing:
        msg = f"{head}lacks column(s) {missing}"
        raise InputError(msg)
    if len(frame) == 0:
        msg = f"{head}has no rows"
        raise InputError(msg)
    values = {}
    for n in names:
        v = pd.to_numeric(frame[n], errors="coerce").to_numpy(dtype=np.float64)
        bad = ~np.isfinite(v)
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            msg = f"{head}row {row + 1}: {n}={frame[n].iloc[row]!r} is not a finite number"
            raise InputError(msg)
        values[n] = v
    return values


def correct_frame(table, frame, clip: bool = False):
    """Correct many actions at once: a frame with every treatment column (metres) and
    optionally ``sample``; returns ``sample``, the corrected treatments, ``p_current``,
    ``p_solution``, ``changed`` (the changed variables, ``;``-separated) and ``reached``.

    ``table`` is what a source's ``table(...)`` gives (a lookup table, or a balance model's
    policy): anything with ``space`` and ``answers(values, clip)``
    (:class:`search.core.protocol.Answers`).

    The output is the input of ``python -m mjxstack.rollout --params``. A value that is not a
    finite number, or outside its variable's range (unless ``clip``), is an
    :class:`search.InputError` naming its row and column.
    """
    import numpy as np
    import pandas as pd

    from search.core.errors import InputError
    from stackfix.values import whole_numbers

    names = table.space.names
    values = numeric_columns(frame, names)
    if "sample" in frame.columns:
        sample = whole_numbers(frame["sample"], "sample", "the actions", InputError)
        _, first, counts = np.unique(sample, return_index=True, return_counts=True)
        if (counts > 1).any():
            dup = int(sample[first[np.flatnonzero(counts > 1)[0]]])
            msg = f"the actions hold sample {dup} more than once; samples must be unique"
            raise InputError(msg)
    else:
        sample = np.arange(len(frame), dtype=np.int64)
    ans = table.answers(values, clip)
    out = pd.DataFrame({"sample": sample})
    for n in names:
        out[n] = ans.corrected[n]
    out["p_current"] = ans.p
    out["p_solution"] = ans.p_solution
    # The changed variables as text, one string per distinct pattern (at most 2^k of them).
    weights = 1 << np.arange(len(names), dtype=np.int64)
    code = ans.changed.astype(np.int64) @ weights
    patterns, inverse = np.unique(code, return_inverse=True)
    text = np.array(
        [";".join(n for j, n in enumerate(names) if c >> j & 1) for c in patterns], dtype=object
    )
    out["changed"] = text[inverse]
    out["reached"] = ans.reached.astype(int)
    return out


def write_csv(frame, path) -> None:
    """Write a frame as CSV atomically, floats in their shortest exact form (Arrow's writer:
    about ten times faster than pandas' on tens of thousands of rows)."""
    import pyarrow as pa
    import pyarrow.csv as pcsv

    from stackfix.files import atomic_write

    table = pa.Table.from_pandas(frame, preserve_index=False)
    atomic_write(path, lambda tmp: pcsv.write_csv(table, tmp))
