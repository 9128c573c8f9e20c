"""How sharply a predictor separates towers that fall from towers that stand.

A policy flags the towers with the lowest success probability; catching a share of the
failures costs the successful towers flagged along with them. :func:`sharpness` reports, for
a predictor's success probabilities on towers with known outcomes, the false alarms needed to
catch given shares of the failures (flagging in order of increasing p, ties together) and the
ROC-AUC (the probability that a random failure has a lower p than a random success, ties
counted half), with no thresholds chosen: the comparison of two predictors on the same towers.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from search.core.errors import InputError

__all__ = ["sharpness"]


def sharpness(
    p: np.ndarray, stood: np.ndarray, caught: Sequence[float] = (0.99, 0.995)
) -> dict[str, float]:
    """False alarms at shares of failures caught, and ROC-AUC.

    Parameters
    ----------
    p
        ``(n,)`` predicted success probabilities.
    stood
        ``(n,)`` bool: the tower stood (uncorrected).
    caught
        Shares of the failures to catch.

    Returns
    -------
    dict
        ``{"auc": ..., "false_alarms_at_99%": ..., ...}`` (one key per share, named by its
        percentage) and ``"n"``, ``"failures"``.

    Examples
    --------
    >>> p = np.array([0.1, 0.2, 0.15, 0.9, 0.8, 0.25])
    >>> stood = np.array([False, False, True, True, True, False])
    >>> s = sharpness(p, stood, caught=(1.0,))
    >>> s["false_alarms_at_100%"], round(s["auc"], 3)
    (0.3333333333333333, 0.778)
    """
    p = np.asarray(p, dtype=np.float64)
    ok = np.asarray(stood, dtype=bool)
    if p.shape != ok.shape or p.ndim != 1:
        msg = f"p {p.shape} and stood {ok.shape} must be 1-D arrays of one length"
        raise InputError(msg)
    fail = ~ok
    if not fail.any() or not ok.any():
        msg = "sharpness needs towers that stood and towers that fell"
        raise InputError(msg)
    p = np.where(np.isnan(p), -np.inf, p)  # an undefined p is flagged first
    order = np.argsort(p, kind="stable")
    ps, fs = p[order], fail[order]
    # cumulative counts at the end of each run of equal p (ties are flagged together)
    last = np.r_[ps[1:] != ps[:-1], True]
    cum_fail = np.cumsum(fs)[last]
    cum_ok = np.cumsum(~fs)[last]
    out: dict[str, float] = {"n": int(len(p)), "failures": int(fail.sum())}
    for c in caught:
        if not 0 < c <= 1:
            msg = f"caught share {c!r} must be in (0, 1]"
            raise InputError(msg)
        need = c * fail.sum()
        k = int(np.searchsorted(cum_fail, need - 1e-9))
        out[f"false_alarms_at_{100 * c:g}%"] = float(cum_ok[k] / ok.sum())
    # ROC-AUC by ranks (ties count half)
    from scipy.stats import rankdata

    ranks = rankdata(-p)  # failures should have low p: rank them high
    n1, n0 = int(fail.sum()), int(ok.sum())
    out["auc"] = float((ranks[fail].sum() - n1 * (n1 + 1) / 2) / (n1 * n0))
    return out
