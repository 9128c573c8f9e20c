"""Consistent extension of a CPDAG (or any PDAG) to a DAG, by Dor and Tarsi (1992).

Repeatedly pick a node x that is a sink among the remaining nodes (no directed arc
leaves it) and whose undirected neighbours are each adjacent to all of x's other
adjacent nodes; orient every undirected edge at x into x and remove x. The result has
the same skeleton and v-structures as the input. If at some point no such node exists
the PDAG has no consistent extension. Ties are broken by node order, so the answer is
deterministic.
"""

from __future__ import annotations

import networkx as nx

from bn.errors import StructureError

__all__ = ["cextend"]


def cextend(cpdag: nx.DiGraph) -> nx.DiGraph:
    """A DAG in the equivalence class of ``cpdag`` (Dor and Tarsi's consistent extension).

    Parameters
    ----------
    cpdag
        A ``networkx.DiGraph`` whose undirected edges are stored in both directions.

    Returns
    -------
    networkx.DiGraph
        The same skeleton and v-structures, every edge directed.

    Raises
    ------
    StructureError
        If the graph is not a DiGraph or has no consistent extension.

    Examples
    --------
    >>> import networkx as nx
    >>> cpdag = nx.DiGraph([("A", "B"), ("B", "A"), ("B", "C"), ("D", "C")])
    >>> sorted(cextend(cpdag).edges)
    [('B', 'A'), ('B', 'C'), ('D', 'C')]
    """
    if not isinstance(cpdag, nx.DiGraph):
        msg = f"cpdag must be a networkx.DiGraph, got {type(cpdag).__name__}"
        raise StructureError(msg)
    order = list(cpdag.nodes)
    children = {n: set() for n in order}
    undirected = {n: set() for n in order}
    for u, v in cpdag.edges:
        if u == v:
            msg = f"cpdag has a self-loop at {u!r}"
            raise StructureError(msg)
        if cpdag.has_edge(v, u):
            undirected[u].add(v)
        else:
            children[u].add(v)
    parents = {n: set() for n in order}
    for u in order:
        for v in children[u]:
            parents[v].add(u)

    dag = nx.DiGraph()
    dag.add_nodes_from(order)
    dag.add_edges_from((u, v) for u in order for v in children[u])
    remaining = set(order)
    while remaining:
        for x in order:
            if x not in remaining or children[x] & remaining:
                continue
            nbrs = undirected[x] & remaining
            adjacent = nbrs | (parents[x] & remaining)
            ok = all(
                w == y or w in undirected[y] or w in children[y] or w in parents[y]
                for y in nbrs
                for w in adjacent
            )
            if ok:
                break
        else:
            left = sorted(remaining, key=order.index)
            msg = f"the PDAG has no consistent extension (stuck with nodes {left})"
            raise StructureError(msg)
        for y in nbrs:
            dag.add_edge(y, x)
        remaining.discard(x)
    if not nx.is_directed_acyclic_graph(dag):
        cycle = " -> ".join(str(u) for u, _ in nx.find_cycle(dag))
        msg = f"the PDAG has no consistent extension: its directed arcs form a cycle ({cycle})"
        raise StructureError(msg)
    return dag
