"""Answers of a lookup table for many actions at once (numpy arrays over rows).

:meth:`search.LookupTable.lookup` answers one action; experiments, the closed loop and batch
corrections ask for tens of thousands, so :func:`table_answers` does the same interval lookup,
state indexing and mid-interval correction vectorised. The two are tested to agree row by row.
"""

from __future__ import annotations

from typing import Any

__all__ = ["TableAnswers", "table_answers"]


class TableAnswers:
    """:meth:`search.LookupTable.lookup` for many rows at once (numpy arrays over rows).

    ``p`` (current success probability), ``needs`` (``not p > epsilon``), ``reached``,
    ``changed`` (per variable, rows x variables), ``corrected`` (name -> values: changed
    variables at the middle of their new interval, the others as given), ``p_solution`` and
    ``support`` (p and training rows of the action that will run: the correction of a flagged
    plan, else the plan itself; support -1 where the model records none).
    """

    def __init__(self, p, needs, reached, changed, corrected, names, p_solution, support):
        self.p, self.needs, self.reached = p, needs, reached
        self.changed, self.corrected, self.names = changed, corrected, tuple(names)
        self.p_solution, self.support = p_solution, support

    @property
    def any_changed(self):
        return self.changed.any(axis=1)


def table_answers(table, values: dict[str, Any], clip: bool = False) -> TableAnswers:
    """Vectorised lookup: the same answers as ``table.lookup`` row by row, in one pass.

    Intervals follow bnlearn's rule as :meth:`search.StateSpace.states_of`; a value outside its
    variable's range is a :class:`search.RangeError` naming the row, or with ``clip`` moved to
    the nearest end of the range, as ``lookup`` does.

    Parameters
    ----------
    table
        The lookup table.
    values
        Every treatment variable of the table -> an array (metres).
    clip
        Move values outside their range to its nearest end.

    Returns
    -------
    TableAnswers
        Per row: p, the flag, whether the target is reached, the changed variables, the
        corrected values, and the p and support of the action that will run.

    Examples
    --------
    >>> from search.paper.table.build import build_table
    >>> from search.paper.synthetic import E1_SIZES, random_model
    >>> model = random_model(1, E1_SIZES, seed=11)
    >>> values = {"xOff_1": [0.0, 0.02], "yOff_1": [0.0, 0.0], "dropOff_1": [0.01, 0.01]}
    >>> ans = table_answers(build_table(model), values)
    >>> ans.needs.tolist(), ans.changed.sum(axis=1).tolist()
    ([True, False], [1, 0])
    """
    import numpy as np

    from search.core.actions import check_actions

    space = table.space
    vals = check_actions(values, space.names, space.ranges, clip)
    state = space.states_of(vals)
    flat = space.flat_of(state)
    p = np.asarray(table.p)[flat]
    solution = np.asarray(table.solution)[flat]
    reached = np.asarray(table.reached)[flat].astype(bool)
    ok = ~table.options.flags(p)
    solution = np.where(ok, flat, solution)
    sol_state = np.stack(np.unravel_index(solution, space.shape), axis=1)
    reached = reached | ok
    changed = sol_state != state
    corrected = {}
    for i, name in enumerate(space.names):
        mids = np.asarray(space.midpoints[i], dtype=np.float64)
        corrected[name] = np.where(changed[:, i], mids[sol_state[:, i]], vals[name])
    return TableAnswers(
        p,
        ~ok,
        reached,
        changed,
        corrected,
        space.names,
        np.asarray(table.p)[solution],
        np.asarray(table.support)[solution],
    )
