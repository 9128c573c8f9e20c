"""Answers of a lookup table for many actions at once (numpy arrays over rows).

:meth:`search.LookupTable.lookup` answers one action with the standard library only (the fast
path of ``stackfix correct``); experiments and batch corrections ask for tens of thousands, so
:func:`table_answers` does the same interval lookup, state indexing and mid-interval correction
vectorised. The two are tested to agree row by row.
"""

from __future__ import annotations

from typing import Any

__all__ = ["TableAnswers", "table_answers", "table_array"]


class TableAnswers:
    """:meth:`search.LookupTable.lookup` for many rows at once (numpy arrays over rows).

    ``p`` (current success probability), ``needs`` (``not p > epsilon``), ``reached``,
    ``changed`` (per variable, rows x variables) and ``corrected`` (name -> values: changed
    variables at the middle of their new interval, the others as given).
    """

    def __init__(self, p, needs, reached, changed, corrected, names) -> None:
        self.p, self.needs, self.reached = p, needs, reached
        self.changed, self.corrected, self.names = changed, corrected, tuple(names)

    @property
    def any_changed(self):
        return self.changed.any(axis=1)


def table_array(table, name: str, dtype):
    """One of a lookup table's flat arrays (``p``, ``solution``, ...) as a numpy array."""
    import numpy as np

    arr = getattr(table, name)
    if hasattr(arr, "materialize"):
        arr = arr.materialize()
    return np.frombuffer(arr, dtype=dtype) if not isinstance(arr, np.ndarray) else arr


def table_answers(table, values: dict[str, Any]) -> TableAnswers:
    """Vectorised lookup: the same answers as ``table.lookup`` row by row, in one pass.

    ``values`` maps every treatment variable of the table to an array (metres). Intervals
    follow bnlearn's rule as :meth:`search.StateSpace.interval` (first closed, then
    right-closed, values outside the range clipped to the end intervals).
    """
    import numpy as np

    space = table.space
    vals = {n: np.asarray(values[n], dtype=np.float64) for n in space.names}
    n = len(next(iter(vals.values())))
    state = np.empty((n, len(space.names)), dtype=np.int64)
    for i, name in enumerate(space.names):
        inner = np.asarray(space.edges[i][1:-1], dtype=np.float64)
        state[:, i] = np.searchsorted(inner, vals[name], side="left")
    flat = np.ravel_multi_index(tuple(state.T), space.shape)
    p = table_array(table, "p", np.float64)[flat]
    solution = table_array(table, "solution", np.int32)[flat]
    reached = table_array(table, "reached", np.uint8)[flat].astype(bool)
    ok = p > table.epsilon
    sol_state = np.stack(np.unravel_index(solution, space.shape), axis=1)
    sol_state[ok] = state[ok]
    reached = reached | ok
    changed = sol_state != state
    corrected = {}
    for i, name in enumerate(space.names):
        mids = np.asarray(space.midpoints[i], dtype=np.float64)
        corrected[name] = np.where(changed[:, i], mids[sol_state[:, i]], vals[name])
    return TableAnswers(p, ~ok, reached, changed, corrected, space.names)
