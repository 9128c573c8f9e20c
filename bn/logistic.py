"""A binary outcome as the AND of latent causes with logistic CPDs on continuous parents.

The table-CPD version of this structure is :func:`bn.fit_and_gate`: ``child = 1`` iff every
gate is 1 and every latent binary cause is 1, each cause depending on its own parents. Here a
cause's parents are continuous (e.g. the overhang of a tower level, in metres) and its CPD is
logistic,

    P(f = 1 | parents) = sigmoid(w_f0 + sum_i w_fi * parent_i),

the *noisy-AND* with logistic links of causal-independence models (Heckerman & Breese 1996,
"Causal independence for probability assessment and inference using Bayesian networks"). A
sharp physical threshold (a level tips when its centre of mass passes the edge of the face
below) is a steep sigmoid: the table version needs very fine intervals near the edge to follow
it, and as many rows per interval, where a few weights do.

With the causes latent and independent given their parents, ``P(child = 1 | parents) =
prod_f sigmoid(t_f)`` on the rows whose gates hold. :func:`fit_logistic_and` maximises that
likelihood (rows with ``child = 0`` contribute ``log(1 - prod_f sigmoid(t_f))``) times a
Gaussian prior on the standardised slopes (a MAP estimate; the intercepts are flat), by
L-BFGS with the exact gradient.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from bn.errors import DataError

__all__ = ["LogisticAnd", "LogisticCause", "and_probability", "fit_logistic_and"]


@dataclass(frozen=True)
class LogisticCause:
    """One latent cause: its parents and the weights of its logistic CPD (raw units).

    ``weights[0]`` is the intercept, ``weights[i]`` multiplies ``parents[i - 1]``.
    """

    name: str
    parents: tuple[str, ...]
    weights: tuple[float, ...]

    def logit(self, values: Mapping[str, np.ndarray]) -> np.ndarray:
        """``w_0 + sum_i w_i * parent_i`` for arrays of parent values."""
        t = np.full(np.shape(values[self.parents[0]]) if self.parents else (), self.weights[0])
        for w, p in zip(self.weights[1:], self.parents, strict=True):
            t = t + w * np.asarray(values[p], dtype=np.float64)
        return t

    def to_json(self) -> dict:
        return {"name": self.name, "parents": list(self.parents), "weights": list(self.weights)}

    @classmethod
    def from_json(cls, obj) -> LogisticCause:
        try:
            cause = cls(
                str(obj["name"]),
                tuple(str(p) for p in obj["parents"]),
                tuple(float(w) for w in obj["weights"]),
            )
        except (KeyError, TypeError, ValueError) as exc:
            msg = f"malformed logistic cause {obj!r}: {exc}"
            raise DataError(msg) from None
        if len(cause.weights) != len(cause.parents) + 1 or not np.all(np.isfinite(cause.weights)):
            msg = f"logistic cause {cause.name!r}: expected {len(cause.parents) + 1} finite weights"
            raise DataError(msg)
        return cause


@dataclass(frozen=True)
class LogisticAnd:
    """The fitted causes of one AND-gated outcome and how the fit went.

    ``n`` rows (those whose gates held), ``failures`` of them with ``child = 0``;
    ``log_likelihood`` is the data's (without the prior).
    """

    causes: tuple[LogisticCause, ...]
    n: int
    failures: int
    log_likelihood: float
    iterations: int
    converged: bool


def and_probability(causes: Sequence[LogisticCause], values: Mapping[str, np.ndarray]):
    """``prod_f P(f = 1 | parents)`` for arrays of parent values (the gates assumed 1).

    Parameters
    ----------
    causes
        The fitted causes (:attr:`LogisticAnd.causes`).
    values
        Parent name -> values (arrays of one shape, or numbers).

    Returns
    -------
    np.ndarray
        P(child = 1 | parents), the shape of the values.

    Examples
    --------
    >>> c = LogisticCause("f", ("|a|",), (8.0, -10.0))  # tips at |a| = 0.8
    >>> np.round(and_probability([c], {"|a|": np.array([0.0, 0.8, 1.6])}), 3)
    array([1. , 0.5, 0. ])
    """
    from scipy.special import log_expit

    shape = np.broadcast(*(np.asarray(v) for v in values.values())).shape if values else ()
    total = np.zeros(shape)
    for c in causes:
        total = total + log_expit(c.logit(values))
    return np.exp(total)


def fit_logistic_and(
    causes: Mapping[str, Mapping[str, np.ndarray]],
    child: np.ndarray,
    *,
    prior_sd: float = 10.0,
    max_iter: int = 5000,
    tol: float = 1e-9,
) -> LogisticAnd:
    """Fit ``child = AND(causes)`` with logistic CPDs by maximum a posteriori.

    Parameters
    ----------
    causes
        ``{cause name: {parent name: (n,) values}}``: the rows are those whose gates are 1.
    child
        ``(n,)`` 0/1 outcome.
    prior_sd
        Standard deviation of the Gaussian prior on each slope, in units of its parent's
        standard deviation (weak: it only keeps the weights of a cause the data never
        challenge finite).
    max_iter, tol
        L-BFGS limits (on the relative change of the objective).

    Returns
    -------
    LogisticAnd

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> a, b = rng.uniform(-1, 1, 20000), rng.uniform(-1, 1, 20000)
    >>> child = (np.abs(a) < 0.8) & (np.abs(b) < 0.5)
    >>> fit = fit_logistic_and({"fa": {"|a|": np.abs(a)}, "fb": {"|b|": np.abs(b)}}, child)
    >>> [round(-c.weights[0] / c.weights[1], 2) for c in fit.causes]  # the thresholds
    [0.8, 0.5]
    """
    from scipy.optimize import minimize
    from scipy.special import log_expit

    y = np.asarray(child)
    if y.ndim != 1 or not np.isin(y, (0, 1)).all():
        msg = "child must be a 1-D array of 0/1"
        raise DataError(msg)
    if not causes:
        msg = "an AND gate needs at least one latent cause"
        raise DataError(msg)
    n = len(y)
    names = list(causes)
    parents = [list(causes[f]) for f in names]
    mats, means, sds = [], [], []
    for f, ps in zip(names, parents, strict=True):
        cols = [np.asarray(causes[f][p], dtype=np.float64) for p in ps]
        if any(c.shape != (n,) for c in cols):
            msg = f"cause {f!r}: every parent needs one value per row ({n})"
            raise DataError(msg)
        if any(not np.isfinite(c).all() for c in cols):
            msg = f"cause {f!r}: parent values must be finite"
            raise DataError(msg)
        m = np.stack(cols, 1) if cols else np.zeros((n, 0))
        mu = m.mean(0) if n else np.zeros(m.shape[1])
        sd = m.std(0) if n else np.ones(m.shape[1])
        sd = np.where(sd > 0, sd, 1.0)
        mats.append((m - mu) / sd)
        means.append(mu)
        sds.append(sd)
    sizes = [1 + m.shape[1] for m in mats]
    split = np.cumsum(sizes)[:-1]
    yf = y.astype(np.float64)
    ok = yf == 1

    def objective(w: np.ndarray) -> tuple[float, np.ndarray]:
        parts = np.split(w, split)
        t = np.stack([p[0] + m @ p[1:] for p, m in zip(parts, mats, strict=True)], 1)
        ls = log_expit(t)  # log sigmoid, (n, causes)
        l1 = ls.sum(1)
        p1 = np.exp(l1)
        l0 = np.log(np.maximum(-np.expm1(l1), 1e-300))
        ll = np.where(ok, l1, l0).sum()
        s = -np.expm1(ls)  # 1 - sigmoid = d log sigmoid / dt
        odds = np.where(ok, 0.0, p1 / np.maximum(-np.expm1(l1), 1e-300))
        g = np.where(ok[:, None], s, -odds[:, None] * s)
        grads = []
        prior = 0.0
        for j, (p, m) in enumerate(zip(parts, mats, strict=True)):
            slope = p[1:]
            prior += 0.5 * float(slope @ slope) / prior_sd**2
            grads.append(np.concatenate([[g[:, j].sum()], g[:, j] @ m - slope / prior_sd**2]))
        return -(ll - prior), -np.concatenate(grads)

    w0 = np.concatenate([np.concatenate([[4.0], np.zeros(s - 1)]) for s in sizes])
    res = minimize(
        objective,
        w0,
        jac=True,
        method="L-BFGS-B",
        options={"maxiter": max_iter, "ftol": tol, "gtol": 1e-8},
    )
    parts = np.split(res.x, split)
    fitted = []
    for f, ps, p, mu, sd in zip(names, parents, parts, means, sds, strict=True):
        slopes = p[1:] / sd
        intercept = p[0] - float(slopes @ mu)
        fitted.append(LogisticCause(f, tuple(ps), (float(intercept), *map(float, slopes))))
    prior = sum(0.5 * float(p[1:] @ p[1:]) / prior_sd**2 for p in parts)
    return LogisticAnd(
        causes=tuple(fitted),
        n=int(n),
        failures=int((~ok).sum()),
        log_likelihood=float(-res.fun + prior),
        iterations=int(res.nit),
        converged=bool(res.success),
    )
