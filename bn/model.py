"""A fitted discrete Bayesian network: a DAG, the level labels and one CPT per node.

``cpt(node)`` has one axis per parent, in ``parents(node)`` order, then the node's own
axis last; it sums to 1 over the last axis. Nodes are kept in a topological order. A
model may carry the :class:`~bn.discretize.Discretizer` that produced its data, the number
of training rows behind each parent configuration of each CPT (``support(node)``, recorded
by :func:`bn.fit`) and a free-form ``meta`` dict; all travel with it through
:func:`bn.save`.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence
from typing import Any

import networkx as nx
import numpy as np

from bn.dag import check_dag, topological_order
from bn.errors import StructureError


def _positive_iss(iss: object) -> float:
    """The imaginary sample size: a positive finite number (BDeu's prior weight)."""
    try:
        value = float(iss)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        value = float("nan")
    if not (value > 0 and value != float("inf")):
        msg = f"iss={iss!r}: expected a positive number"
        raise StructureError(msg)
    return value


__all__ = ["DiscreteBN"]

_SUM_TOL = 1e-9


class DiscreteBN:
    """A discrete Bayesian network.

    Parameters
    ----------
    parents
        ``{node: (parent, ...)}``; the order fixes the CPT axes. Its key order is the
        preferred node order (ties in the topological order follow it).
    levels
        ``{node: (label, ...)}``.
    cpts
        ``{node: array}`` of shape ``(r_p1, ..., r_pk, r_node)``, rows summing to 1.
    iss
        Imaginary sample size used to fit it (``None`` if not fitted with a prior).
    support
        Optional ``{node: array}`` of shape ``(r_p1, ..., r_pk)``: the training rows behind
        each parent configuration (a cell resting on a handful of rows is uncertain, however
        sharp its probabilities look).
    discretizer, meta
        Optional; kept as given and saved with the model.
    """

    def __init__(
        self,
        parents: Mapping[str, Sequence[str]],
        levels: Mapping[str, Sequence[str]],
        cpts: Mapping[str, np.ndarray],
        iss: float | None = None,
        discretizer=None,
        meta: dict[str, Any] | None = None,
        support: Mapping[str, np.ndarray] | None = None,
    ) -> None:
        names = [str(n) for n in parents]
        self._parents = {n: tuple(str(p) for p in parents[n]) for n in names}
        unknown = sorted({p for ps in self._parents.values() for p in ps} - set(names))
        if unknown:
            msg = f"parents {unknown} are not nodes of the network {names}"
            raise StructureError(msg)
        for n in names:
            if len(set(self._parents[n])) != len(self._parents[n]):
                msg = f"node {n!r} lists a parent twice: {list(self._parents[n])}"
                raise StructureError(msg)
        missing = [n for n in names if n not in levels or n not in cpts]
        if missing:
            msg = f"no levels or CPT for node(s) {missing}"
            raise StructureError(msg)
        dag = nx.DiGraph()
        dag.add_nodes_from(names)
        dag.add_edges_from((p, n) for n in names for p in self._parents[n])
        check_dag(dag, "network")
        self._dag = dag
        self._nodes = tuple(topological_order(dag, names))
        self._levels = {n: tuple(str(v) for v in levels[n]) for n in names}
        for n in names:
            if len(self._levels[n]) < 2:
                msg = f"node {n!r} has {len(self._levels[n])} level(s); at least 2 are needed"
                raise StructureError(msg)
            labels = self._levels[n]
            repeated = sorted(v for v, k in Counter(labels).items() if k > 1)
            if repeated:
                msg = f"node {n!r} lists the level(s) {repeated} more than once"
                raise StructureError(msg)
        self._cpts = {}
        for n in names:
            arr = np.array(cpts[n], dtype=np.float64)
            want = tuple(len(self._levels[p]) for p in self._parents[n]) + (len(self._levels[n]),)
            if arr.shape != want:
                msg = (
                    f"CPT of {n!r} has shape {arr.shape}; expected {want} (parents "
                    f"{list(self._parents[n])}, then {n!r})"
                )
                raise StructureError(msg)
            if not np.all(np.isfinite(arr)) or (arr < 0).any():
                msg = f"CPT of {n!r} has negative or non-finite entries"
                raise StructureError(msg)
            sums = arr.sum(axis=-1)
            if np.abs(sums - 1).max(initial=0) > _SUM_TOL:
                msg = (
                    f"CPT of {n!r} does not sum to 1 over {n!r} (worst row sums to "
                    f"{sums.flat[np.abs(sums - 1).argmax()]!r})"
                )
                raise StructureError(msg)
            arr.flags.writeable = False
            self._cpts[n] = arr
        self._support = {}
        for n, arr in (support or {}).items():
            if n not in self._cpts:
                msg = f"support given for unknown node {n!r}"
                raise StructureError(msg)
            arr = np.array(arr, dtype=np.int64)
            if arr.shape != self._cpts[n].shape[:-1] or (arr < 0).any():
                msg = (
                    f"support of {n!r} has shape {arr.shape}; expected non-negative counts "
                    f"of shape {self._cpts[n].shape[:-1]}"
                )
                raise StructureError(msg)
            arr.flags.writeable = False
            self._support[n] = arr
        self.iss = None if iss is None else _positive_iss(iss)
        self.discretizer = discretizer
        self.meta = dict(meta) if meta else {}
        self._order = names

    @property
    def nodes(self) -> tuple[str, ...]:
        """Node names in topological order."""
        return self._nodes

    @property
    def dag(self) -> nx.DiGraph:
        """A copy of the network's DAG."""
        return self._dag.copy()

    def parents(self, node: str) -> tuple[str, ...]:
        return self._parents[self._check(node)]

    def children(self, node: str) -> tuple[str, ...]:
        self._check(node)
        return tuple(n for n in self._nodes if node in self._parents[n])

    def levels(self, node: str) -> tuple[str, ...]:
        return self._levels[self._check(node)]

    def cpt(self, node: str) -> np.ndarray:
        """Read-only CPT of ``node``: axes (parents..., node), summing to 1 over the last."""
        return self._cpts[self._check(node)]

    def support(self, node: str) -> np.ndarray | None:
        """Training rows behind each parent configuration of ``node``'s CPT (or ``None``)."""
        return self._support.get(self._check(node))

    @property
    def column_order(self) -> tuple[str, ...]:
        """The node order given at construction (e.g. the data's column order)."""
        return tuple(self._order)

    @property
    def nparams(self) -> int:
        """Free parameters, as bnlearn's ``nparams``: sum of (r - 1) * q over nodes."""
        return int(sum(c.size // c.shape[-1] * (c.shape[-1] - 1) for c in self._cpts.values()))

    def _check(self, node: str) -> str:
        if node not in self._parents:
            msg = f"unknown node {node!r}; known: {list(self._nodes)}"
            raise StructureError(msg)
        return node

    def __repr__(self) -> str:
        return (
            f"DiscreteBN({len(self._nodes)} nodes, {self._dag.number_of_edges()} arcs, "
            f"{self.nparams} parameters)"
        )
