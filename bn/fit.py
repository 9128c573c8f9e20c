"""Bayesian parameter estimation with the BDeu prior, as bnlearn's ``bn.fit(method="bayes")``.

The BDeu prior (likelihood-equivalent uniform Dirichlet) is that of D. Heckerman, D. Geiger
and D. M. Chickering, "Learning Bayesian networks: The combination of knowledge and statistical
data", *Machine Learning* 20 (1995) 197-243.

For node i with r_i levels and q_i parent configurations (declared levels), and counts
n_ijk of level k under configuration j::

    theta_ijk = (n_ijk + iss / (r_i q_i)) / (n_ij + iss / q_i)

so a configuration never seen gets the uniform distribution. Counting is one
``np.bincount`` per node over a combined (parents, node) code; the counts n_ij travel with
the model as its support (``DiscreteBN.support``).
"""

from __future__ import annotations

import networkx as nx
import numpy as np

from bn.dag import check_dag
from bn.data import DiscreteData
from bn.errors import DataError, StructureError
from bn.model import DiscreteBN

__all__ = ["counts", "fit"]


def counts(data: DiscreteData, node: str, parents: tuple[str, ...]) -> np.ndarray:
    """Counts of shape ``(r_p1, ..., r_pk, r_node)`` (first parent slowest)."""
    shape = [data.n_levels(p) for p in parents] + [data.n_levels(node)]
    code = np.zeros(data.n_rows, dtype=np.int64)
    for v, r in zip((*parents, node), shape, strict=True):
        code *= r
        code += data.column(v)
    return np.bincount(code, minlength=int(np.prod(shape))).reshape(shape)


def fit(dag: nx.DiGraph, data: DiscreteData, iss: float = 1.0, **extra) -> DiscreteBN:
    """Fit the CPTs of ``dag`` to ``data``: BDeu posterior means.

    With the BDeu score's prior (Heckerman, Geiger & Chickering 1995), each CPT column is
    the posterior mean under a uniform Dirichlet prior of total weight ``iss`` spread over the
    node's parent configurations and levels; every cell also records its training rows
    (``support``).

    Parameters
    ----------
    dag
        Fully directed and acyclic, over exactly the data's variables; parents are ordered
        as the data's columns.
    data
        The discrete data.
    iss
        The imaginary sample size (> 0).
    **extra
        ``discretizer=``, ``meta=``, passed to :class:`DiscreteBN`.

    Returns
    -------
    DiscreteBN

    Examples
    --------
    >>> from bn import cextend, pc_stable, read_csv
    >>> levels = dict.fromkeys("ASTLBEXD", ("no", "yes"))
    >>> data = read_csv("tests/bn/data/asia.codes.csv.gz", levels=levels, codes=True)
    >>> model = fit(cextend(pc_stable(data).cpdag), data, iss=1.0)
    >>> model.parents("E"), model.cpt("S").shape
    (('T', 'L'), (2, 2))
    """
    check_dag(dag, "dag")
    if not isinstance(data, DiscreteData):
        msg = f"data must be a DiscreteData, got {type(data).__name__}"
        raise DataError(msg)
    if not (isinstance(iss, int | float) and np.isfinite(iss) and iss > 0):
        msg = f"iss must be a positive number, got {iss!r}"
        raise DataError(msg)
    nodes, cols = set(map(str, dag.nodes)), set(data.names)
    if nodes != cols:
        msg = (
            f"dag and data have different variables: only in dag {sorted(nodes - cols)}, "
            f"only in data {sorted(cols - nodes)}"
        )
        raise StructureError(msg)
    rank = {n: i for i, n in enumerate(data.names)}
    parents, cpts, support = {}, {}, {}
    for node in data.names:
        ps = tuple(sorted(dag.predecessors(node), key=rank.__getitem__))
        n = counts(data, node, ps).astype(np.float64)
        r = n.shape[-1]
        q = n.size // r
        cpts[node] = (n + iss / (r * q)) / (n.sum(axis=-1, keepdims=True) + iss / q)
        support[node] = n.sum(axis=-1).astype(np.int64)
        parents[node] = ps
    return DiscreteBN(parents, data.all_levels, cpts, iss=iss, support=support, **extra)
