"""A binary outcome as the AND of latent binary causes, fitted by EM.

Some outcomes need several things to go right at once: a tower stands after cube k only if it
stood before (an observed *gate*, ``onTop_{k-1} = 1``) and it balances along x and along y.
With the causes observed, each would have a small CPT over its own parents; with only the
outcome observed, the outcome's CPT over the union of their parents is a product of those
small tables, which counting (BDeu) cannot exploit. :func:`fit_and_gate` fits that structure:

    child = 1  iff  every gate = 1  and  every latent cause f = 1,
    P(f = 1 | parents of f) = a_f[cell],

with the latent causes independent given their parents. The network keeps the causes as
hidden binary nodes (levels ``"0"``, ``"1"``): each has its parents and a CPT, the child's CPT
is the deterministic AND, so exact inference sums them out like any other node.

EM (Dempster, Laird and Rubin): rows whose gates are not all 1 say nothing about the causes
and are left out. A row with ``child = 1`` has every cause 1; a row with ``child = 0`` has the
causes' joint posterior proportional to ``prod_f a_f^b_f (1 - a_f)^(1 - b_f)`` over the
configurations b other than all ones (2^m - 1 of them for m causes), from which the M-step
takes each cause's expected count per cell. A Beta(alpha, alpha) prior per cell with
``alpha = iss / (2 q_f)`` (the BDeu share of a binary node with q_f parent configurations)
keeps cells without rows at 1/2. The likelihood is invariant under a_f -> c a_f,
a_g -> a_g / c, so the split between the causes is not identified, their product is: only
the product enters predictions.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from bn.data import DiscreteData
from bn.errors import DataError

__all__ = ["AndGate", "fit_and_gate"]


@dataclass(frozen=True)
class AndGate:
    """The fitted causes of one AND-gated outcome.

    ``cpts[f]`` has shape (levels of f's parents..., 2) (``P(f = 0), P(f = 1)`` last);
    ``support[f]`` the rows whose gates were all 1, per parent configuration of ``f``;
    ``child_cpt`` the deterministic AND over (gates..., causes..., child).
    """

    child: str
    gates: tuple[str, ...]
    causes: dict[str, tuple[str, ...]]
    cpts: dict[str, np.ndarray]
    support: dict[str, np.ndarray]
    child_cpt: np.ndarray
    log_likelihood: float
    iterations: int
    converged: bool


def _level(data: DiscreteData, name: str, label: str) -> int:
    levels = list(data.levels(name))
    if label not in levels or len(levels) != 2:
        msg = f"{name!r} must be binary with a level {label!r}, has levels {levels}"
        raise DataError(msg)
    return levels.index(label)


def fit_and_gate(
    data: DiscreteData,
    child: str,
    gates: Sequence[str],
    causes: Mapping[str, Sequence[str]],
    *,
    iss: float = 1.0,
    tol: float = 1e-7,
    max_iter: int = 1000,
) -> AndGate:
    """Fit ``child = AND(gates = 1, causes = 1)`` with latent causes by EM.

    Parameters
    ----------
    data
        Discrete data holding ``child``, the ``gates`` and every cause's parents (not the
        causes: they are latent). ``child`` and the gates are binary with a level ``"1"``.
    child
        The AND-gated outcome.
    gates
        Observed binary parents that must be 1 (e.g. the previous stage's outcome).
    causes
        ``{cause name: (its parents, ...)}``; one cause or more, disjoint from the data's
        variables.
    iss, tol, max_iter
        Prior strength (as BDeu's imaginary sample size); the iterations stop when no row's
        probability ``prod_f a_f`` moves by more than ``tol`` (the split between the causes
        may still drift along the likelihood's flat direction: it does not change a
        prediction), or after ``max_iter``.

    Returns
    -------
    AndGate
        Each cause's CPT and support, the child's deterministic CPT, the EM's report.

    Examples
    --------
    >>> import numpy as np
    >>> from bn.data import DiscreteData
    >>> x, y = np.random.default_rng(0).integers(0, 2, (2, 2000))
    >>> lv = ("0", "1")
    >>> data = DiscreteData.from_columns({"x": x, "y": y, "c": x & y}, {"x": lv, "y": lv, "c": lv})
    >>> gate = fit_and_gate(data, "c", [], {"xOk": ("x",), "yOk": ("y",)})
    >>> gate.cpts["xOk"][:, 1].round(2), gate.converged
    (array([0., 1.]), True)
    """
    if not causes:
        msg = "an AND gate needs at least one latent cause"
        raise DataError(msg)
    clash = sorted(set(causes) & set(data.names))
    if clash:
        msg = f"latent causes {clash} are variables of the data; they must be new names"
        raise DataError(msg)
    if not (isinstance(iss, int | float) and np.isfinite(iss) and iss > 0):
        msg = f"iss must be a positive number, got {iss!r}"
        raise DataError(msg)
    one = _level(data, child, "1")
    keep = np.ones(data.n_rows, dtype=bool)
    for g in gates:
        keep &= data.column(g) == _level(data, g, "1")
    ok = data.column(child)[keep] == one
    names = list(causes)
    cells, shapes = {}, {}
    for f in names:
        parents = tuple(causes[f])
        shape = tuple(data.n_levels(p) for p in parents)
        code = np.zeros(int(keep.sum()), dtype=np.int64)
        for p, r in zip(parents, shape, strict=True):
            code = code * r + data.column(p)[keep]
        cells[f], shapes[f] = code, shape
    size = {f: int(np.prod(shapes[f], dtype=np.int64)) for f in names}
    n_cell = {f: np.bincount(cells[f], minlength=size[f]) for f in names}
    alpha = {f: iss / (2 * size[f]) for f in names}
    m = len(names)
    # Start from each cause's share of the observed success rate in its cells.
    a = {}
    for f in names:
        rate = (np.bincount(cells[f], weights=ok, minlength=size[f]) + 0.5) / (n_cell[f] + 1)
        a[f] = np.clip(rate ** (1.0 / m), 0.02, 0.995)
    configs = [b for b in itertools.product((0, 1), repeat=m) if not all(b)]
    fail = ~ok
    prev = None
    converged = False
    iterations = 0
    loglik = -np.inf
    for iterations in range(1, max_iter + 1):  # noqa: B007 - the count is reported
        pa = [a[f][cells[f]] for f in names]
        prod = np.prod(pa, axis=0)
        p_fail = np.clip(1.0 - prod, 1e-300, None)
        loglik = float(np.log(np.clip(prod[ok], 1e-300, None)).sum() + np.log(p_fail[fail]).sum())
        loglik += float(sum(alpha[f] * (np.log(a[f]) + np.log1p(-a[f])).sum() for f in names))
        if prev is not None and (prod.size == 0 or np.abs(prod - prev).max() <= tol):
            converged = True
            break
        prev = prod
        # E-step: expected value of each cause on the failed rows.
        expect = [np.zeros(int(fail.sum())) for _ in names]
        pf = [p[fail] for p in pa]
        den = p_fail[fail]
        for b in configs:
            w = np.ones_like(den)
            for j, bit in enumerate(b):
                w *= pf[j] if bit else 1.0 - pf[j]
            for j, bit in enumerate(b):
                if bit:
                    expect[j] += w
        # M-step: a_f = (expected ones + alpha) / (rows + 2 alpha), per cell.
        for j, f in enumerate(names):
            ones = np.bincount(cells[f][ok], minlength=size[f]).astype(np.float64)
            ones += np.bincount(cells[f][fail], weights=expect[j] / den, minlength=size[f])
            a[f] = np.clip((ones + alpha[f]) / (n_cell[f] + 2 * alpha[f]), 1e-12, 1 - 1e-12)
    cpts = {f: np.stack([1.0 - a[f], a[f]], axis=-1).reshape(*shapes[f], 2) for f in names}
    support = {f: n_cell[f].reshape(shapes[f]) for f in names}
    shape = [data.n_levels(g) for g in gates] + [2] * m + [2]
    child_cpt = np.zeros(shape)
    child_cpt[..., 1 - one] = 1.0  # child = "0" ...
    ones = tuple(_level(data, g, "1") for g in gates) + (1,) * m
    child_cpt[(*ones, 1 - one)] = 0.0  # ... unless every gate and cause is "1"
    child_cpt[(*ones, one)] = 1.0
    return AndGate(
        child,
        tuple(gates),
        {f: tuple(causes[f]) for f in names},
        cpts,
        support,
        child_cpt,
        loglik,
        iterations,
        converged,
    )
