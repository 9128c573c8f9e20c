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

    shape = np.broadcast_shapes(*(np.shape(v) for v in values.values()))  # any number of them
    total = np.zeros(shape)
    for c in causes:
        total = total + log_expit(c.logit(values))
    return np.exp(total)


def _penalty(d: np.ndarray, split, prior_sd: float) -> float:
    """The prior's penalty, summed cause by cause."""
    return sum(0.5 * float(q @ q) / prior_sd**2 for q in np.split(d, split))


def _prior_center(prior, names, parents, means, sds) -> np.ndarray:
    """The prior's mean in the fit's standardized parameters (zeros without a prior)."""
    if prior is None:
        return np.concatenate([np.zeros(1 + len(ps)) for ps in parents])
    by_name = {c.name: c for c in prior}
    out = []
    for f, ps, mu, sd in zip(names, parents, means, sds, strict=True):
        c = by_name.get(f)
        if c is None or list(c.parents) != list(ps):
            got = None if c is None else list(c.parents)
            msg = f"prior: cause {f!r} needs parents {list(ps)}, the prior has {got}"
            raise DataError(msg)
        slopes = np.asarray(c.weights[1:], dtype=np.float64)
        if not np.isfinite(c.weights).all():
            msg = f"prior: cause {f!r} has weights that are not finite"
            raise DataError(msg)
        out.append(np.concatenate([[c.weights[0] + float(slopes @ mu)], slopes * sd]))
    return np.concatenate(out)


def fit_logistic_and(
    causes: Mapping[str, Mapping[str, np.ndarray]],
    child: np.ndarray,
    *,
    prior_sd: float = 10.0,
    max_iter: int = 5000,
    tol: float = 1e-9,
    prior: Sequence[LogisticCause] | None = None,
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
    prior
        Causes learned elsewhere (the same names and parents, e.g. another task's): the
        prior's mean is their weights instead of zero slopes, and their intercepts are held to
        it too, each parameter with ``prior_sd`` (in units of its parent's standard deviation
        here): a few rows then move the weights only as far as they show. None: the weak
        prior above.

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

    Twenty rows alone place a threshold poorly; held to an earlier task's causes, they move it
    only as far as they show:

    >>> few = {f: {p: v[:20] for p, v in ps.items()} for f, ps in
    ...        {"fa": {"|a|": np.abs(a)}, "fb": {"|b|": np.abs(b)}}.items()}
    >>> near = fit_logistic_and(few, child[:20], prior=fit.causes, prior_sd=0.5)
    >>> [round(-c.weights[0] / c.weights[1], 1) for c in near.causes]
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
    center = _prior_center(prior, names, parents, means, sds)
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
        d = (w - center) * held
        grads = np.concatenate(
            [np.concatenate([[g[:, j].sum()], g[:, j] @ m]) for j, m in enumerate(mats)]
        )
        pen = _penalty(d, split, prior_sd)
        return -(ll - pen), -(grads - d / prior_sd**2)

    # the parameters the prior holds: every slope; the intercepts too when it has a centre
    held = np.concatenate(
        [np.concatenate([[float(prior is not None)], np.ones(s - 1)]) for s in sizes]
    )
    w0 = (
        center.copy()
        if prior is not None
        else np.concatenate([np.concatenate([[4.0], np.zeros(s - 1)]) for s in sizes])
    )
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
    pen = _penalty((res.x - center) * held, split, prior_sd)
    return LogisticAnd(
        causes=tuple(fitted),
        n=int(n),
        failures=int((~ok).sum()),
        log_likelihood=float(-res.fun + pen),
        iterations=int(res.nit),
        converged=bool(res.success),
    )
