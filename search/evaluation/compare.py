"""Where two policies decide the same towers differently, and whose towers stood there.

Two :class:`search.Evaluation` of the same test towers (say a three-cube model on the whole plan
and a one-cube model on each cube alone) each flagged some towers and simulated their
corrections. :func:`disagreement` counts the towers where they differ (one flags and the other
does not, or both flag and correct differently) and, for each such case, how many towers stood
under each policy and how many stood without any correction: every decision was simulated, so
the comparison needs no further simulation.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

__all__ = ["Cases", "Disagreement", "disagreement"]


@dataclass(frozen=True)
class Cases:
    """Towers of one case, and how many stood under each policy and without correction."""

    towers: int
    first_stood: int
    second_stood: int
    stood_uncorrected: int


@dataclass(frozen=True)
class Disagreement:
    """The cases of :func:`disagreement`; ``total`` is every tower where the two differ."""

    first_only: Cases  # the first policy flags the tower, the second does not
    second_only: Cases  # the second flags it, the first does not
    both_differ: Cases  # both flag it and correct it differently
    total: Cases

    def to_json(self) -> dict:
        return asdict(self)


def disagreement(first, second) -> Disagreement:
    """Compare two evaluations of the same test towers decision by decision.

    Parameters
    ----------
    first, second
        :class:`search.Evaluation` of one test set (their ``towers`` frames: flag, corrected
        plan, outcome per tower).

    Returns
    -------
    Disagreement

    Examples
    --------
    >>> import pandas as pd
    >>> from types import SimpleNamespace as Ev
    >>> def towers(flagged, ok, x):
    ...     return Ev(towers=pd.DataFrame({"sample": [0, 1, 2], "flagged": flagged, "ok": ok,
    ...         "baseline_ok": [False, True, False], "xOff_1": x}))
    >>> d = disagreement(towers([True, False, True], [True, True, True], [0.0, 0.01, 0.0]),
    ...                  towers([False, False, True], [False, True, True], [0.02, 0.01, 0.01]))
    >>> d.first_only, d.total.towers
    (Cases(towers=1, first_stood=1, second_stood=0, stood_uncorrected=0), 2)
    """
    a = first.towers.set_index("sample").sort_index()
    b = second.towers.set_index("sample").sort_index()
    if not a.index.equals(b.index):
        msg = "the two evaluations are of different test towers"
        raise ValueError(msg)
    plan = [c for c in a.columns if c.split("_")[0] in ("xOff", "yOff", "dropOff")]
    same_plan = (a[plan].to_numpy() == b[plan].to_numpy()).all(axis=1)
    fa, fb = a["flagged"].to_numpy(bool), b["flagged"].to_numpy(bool)
    ok_a, ok_b = a["ok"].to_numpy(bool), b["ok"].to_numpy(bool)
    base_ok = a["baseline_ok"].to_numpy(bool)

    def cases(mask: np.ndarray) -> Cases:
        return Cases(
            int(mask.sum()),
            int((mask & ok_a).sum()),
            int((mask & ok_b).sum()),
            int((mask & base_ok).sum()),
        )

    both = fa & fb & ~same_plan
    return Disagreement(cases(fa & ~fb), cases(~fa & fb), cases(both), cases((fa != fb) | both))
