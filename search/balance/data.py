"""The towers a balance learner reads: numbers checked, incomplete rows dropped and counted,
0/1 outcomes, the goal and the offsets' ranges (shared by learning and adaptation)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from search.core.errors import InputError, ModelError
from search.core.goal import Goal
from search.core.towers import check_data_set, numbers
from stackfix.variables import SUPPORT, treatment_of

__all__ = ["Towers", "prepare"]


@dataclass(frozen=True)
class Towers:
    """The usable rows of a data set, as arrays."""

    values: dict[str, np.ndarray]  # treatment -> (n,) float64
    outcomes: dict[str, np.ndarray]  # onTop_k -> (n,) int8, in stage order
    n: int
    n_dropped: int
    dropped: dict[str, int]  # why: "outcomes" (one missing) or "treatments" (one not finite)
    goal: Goal
    ranges: dict[str, tuple[float, float]]  # the support, widened to the rows'


def prepare(frame, exp, goal: Goal | None = None) -> Towers:
    """The rows of ``frame`` (a pandas DataFrame) a balance model learns from.

    Parameters
    ----------
    frame
        ``xOff_i, yOff_i, dropOff_i, onTop_i`` for the experiment's cubes.
    exp
        The experiment (``mjxstack.experiments.experiment``): the height and the columns.
    goal
        The goal; default ``onTop_N = 1``.

    Raises
    ------
    ModelError
        A column is missing or not numbers, the data fail :func:`search.core.towers.check_towers`,
        an outcome is not 0/1, or no tower stood or none fell.

    Examples
    --------
    >>> import pandas as pd
    >>> from mjxstack.experiments import experiment
    >>> frame = pd.DataFrame({"xOff_1": [0.0, 0.03, None], "yOff_1": [0.0, 0.0, 0.0],
    ...                       "dropOff_1": [0.01] * 3, "onTop_1": [1, 0, 1]})
    >>> t = prepare(frame, experiment("e1"))
    >>> t.n, t.dropped, t.goal.variable
    (2, {'outcomes': 0, 'treatments': 1}, 'onTop_1')
    """
    treatments, outcomes = exp.treatments, exp.outcomes
    check_data_set(frame, exp, ModelError)
    cols = {c: numbers(frame, c, ModelError) for c in (*treatments, *outcomes)}
    ok_t = np.logical_and.reduce([np.isfinite(cols[t]) for t in treatments])
    ok_o = np.logical_and.reduce([~np.isnan(cols[o]) for o in outcomes])
    keep = ok_t & ok_o
    dropped = {"outcomes": int((~ok_o).sum()), "treatments": int((ok_o & ~ok_t).sum())}
    for o in outcomes:
        bad = keep & (cols[o] != 0) & (cols[o] != 1)
        if bad.any():
            msg = f"column {o} must hold 0/1, found {cols[o][bad][0]!r}"
            raise ModelError(msg)
    n = int(keep.sum())
    goal = goal or Goal(outcomes[-1], ("1",))
    if goal.variable not in outcomes:
        msg = (
            f"goal {goal} is not an outcome of these towers ({outcomes[0]}..{outcomes[-1]}); "
            f"give --goal onTop_k=1 with k in 1..{len(outcomes)}"
        )
        raise InputError(msg)
    if n < 2 or len(np.unique(cols[goal.variable][keep])) < 2:
        msg = (
            f"{n} usable row(s), and a model needs towers that stood and towers that fell "
            f"({goal.variable})"
        )
        raise ModelError(msg)
    values = {t: cols[t][keep] for t in treatments}
    ranges = {}
    for t in treatments:
        lo, hi = SUPPORT[treatment_of(t)]
        ranges[t] = (min(lo, float(values[t].min())), max(hi, float(values[t].max())))
    return Towers(
        values=values,
        outcomes={o: cols[o][keep].astype(np.int8) for o in outcomes},
        n=n,
        n_dropped=int((~keep).sum()),
        dropped=dropped,
        goal=goal,
        ranges=ranges,
    )
