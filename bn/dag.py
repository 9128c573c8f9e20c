"""Directed acyclic graphs as networkx DiGraphs: checks, topological order, model strings.

A DAG here is a ``networkx.DiGraph`` whose nodes are variable names. A CPDAG uses the
same type with an undirected edge stored as both directions, so "is this a DAG" must
also reject such pairs. bnlearn's model strings (``[A][B|A][C|A:B]``) are read and
written for the reference files.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

import networkx as nx

from bn.errors import StructureError

__all__ = ["ancestral_nodes", "check_dag", "modelstring", "parse_modelstring", "topological_order"]


def ancestral_nodes(network, targets) -> list[str]:
    """``targets`` and all their ancestors, in ``network.nodes`` order.

    The other nodes are barren for a query on ``targets``: summed out, their CPTs give one.

    Parameters
    ----------
    network
        Any object with ``nodes`` and ``parents(node)`` (e.g. :class:`bn.DiscreteBN`).
    targets
        The query's variables.

    Returns
    -------
    list of str

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> parents = {"A": (), "B": ("A",), "C": ("B",), "D": ()}
    >>> net = SimpleNamespace(nodes=list(parents), parents=parents.get)
    >>> ancestral_nodes(net, ["C"])
    ['A', 'B', 'C']
    """
    keep: set[str] = set()
    stack = list(targets)
    while stack:
        v = stack.pop()
        if v not in keep:
            keep.add(v)
            stack.extend(network.parents(v))
    return [n for n in network.nodes if n in keep]


def check_dag(graph, what: str = "graph") -> nx.DiGraph:
    """Return ``graph`` if it is a fully directed acyclic ``nx.DiGraph``, else raise."""
    if not isinstance(graph, nx.DiGraph):
        msg = f"{what} must be a networkx.DiGraph, got {type(graph).__name__}"
        raise StructureError(msg)
    loops = list(nx.selfloop_edges(graph))
    if loops:
        msg = f"{what} has a self-loop at {loops[0][0]!r}"
        raise StructureError(msg)
    both = sorted((u, v) for u, v in graph.edges if graph.has_edge(v, u) and str(u) < str(v))
    if both:
        u, v = both[0]
        msg = (
            f"{what} is partially directed: {len(both)} undirected edge(s), e.g. {u!r} - {v!r}; "
            "orient it first (e.g. bn.cextend)"
        )
        raise StructureError(msg)
    if not nx.is_directed_acyclic_graph(graph):
        cycle = nx.find_cycle(graph)
        path = " -> ".join(str(u) for u, _ in cycle) + f" -> {cycle[0][0]}"
        msg = f"{what} is cyclic: {path}"
        raise StructureError(msg)
    return graph


def topological_order(dag: nx.DiGraph, priority: Sequence[str] | None = None) -> list[str]:
    """A topological order of ``dag``; among ready nodes the one earliest in ``priority`` first.

    Parameters
    ----------
    dag
        A fully directed acyclic ``networkx.DiGraph``.
    priority
        Tie-breaking order of the nodes (default: the graph's node order).

    Returns
    -------
    list of str

    Examples
    --------
    >>> topological_order(parse_modelstring("[C][A][B|A:C]"), priority=["A", "B", "C"])
    ['A', 'C', 'B']
    """
    check_dag(dag, "dag")
    rank = {n: i for i, n in enumerate(priority if priority is not None else list(dag.nodes))}
    missing = [n for n in dag.nodes if n not in rank]
    for n in missing:
        rank[n] = len(rank)
    return list(nx.lexicographical_topological_sort(dag, key=lambda n: rank[n]))


_TOKEN = re.compile(r"\[([^\[\]|]+)(?:\|([^\[\]]*))?\]")


def parse_modelstring(text: str) -> nx.DiGraph:
    """Read a bnlearn model string such as ``[A][C][B|A:C]`` into a DAG.

    Parameters
    ----------
    text
        One ``[node|parent:parent...]`` group per node.

    Returns
    -------
    networkx.DiGraph

    Raises
    ------
    StructureError
        For a malformed string or a cyclic graph.

    Examples
    --------
    >>> sorted(parse_modelstring("[A][C][B|A:C]").edges)
    [('A', 'B'), ('C', 'B')]
    """
    text = text.strip()
    g = nx.DiGraph()
    pos = 0
    for m in _TOKEN.finditer(text):
        if m.start() != pos:
            msg = f"malformed model string at position {pos}: {text[pos : pos + 20]!r}"
            raise StructureError(msg)
        pos = m.end()
        node = m.group(1).strip()
        g.add_node(node)
        if m.group(2):
            for parent in m.group(2).split(":"):
                g.add_edge(parent.strip(), node)
    if pos != len(text) or not len(g):
        msg = f"malformed model string at position {pos}: {text[pos : pos + 20]!r}"
        raise StructureError(msg)
    return check_dag(g, "model string")


def modelstring(dag: nx.DiGraph, priority: Sequence[str] | None = None) -> str:
    """bnlearn's model string of a DAG, nodes in topological order.

    Parameters
    ----------
    dag
        A fully directed acyclic ``networkx.DiGraph``.
    priority
        Tie-breaking order of the nodes and of each node's parents.

    Returns
    -------
    str

    Examples
    --------
    >>> import networkx as nx
    >>> modelstring(nx.DiGraph([("A", "B"), ("C", "B")]))
    '[A][C][B|A:C]'
    """
    order = topological_order(dag, priority)
    rank = {n: i for i, n in enumerate(priority or order)}
    parts = []
    for n in order:
        ps = sorted(dag.predecessors(n), key=lambda p: rank.get(p, len(rank)))
        parts.append(f"[{n}|{':'.join(ps)}]" if ps else f"[{n}]")
    return "".join(parts)
