"""Test helpers: the bnlearn reference files (``tests/bn/data``) and an independent CPDAG
construction. A reference file that is missing fails the test that needs it."""

from __future__ import annotations

import json
from itertools import combinations
from pathlib import Path

import networkx as nx
import pytest

import bn

REF = Path(__file__).resolve().parent / "data"
DATASETS = ("learning.test", "asia", "alarm")


def ref_path(name: str) -> Path:
    path = REF / name
    if not path.exists():
        pytest.fail(f"bnlearn reference file {path} is missing (see tests/bn/data/README.md)")
    return path


def ref_json(name: str):
    return json.loads(ref_path(name).read_text())


_DATA: dict[str, bn.DiscreteData] = {}


def ref_data(name: str) -> bn.DiscreteData:
    if name not in _DATA:
        levels = ref_json(f"{name}.levels.json")
        _DATA[name] = bn.read_csv(ref_path(f"{name}.codes.csv.gz"), levels, codes=True)
    return _DATA[name]


def ref_dag(name: str) -> nx.DiGraph:
    return bn.parse_modelstring(ref_path(f"{name}.modelstring.txt").read_text())


def true_cpdag(dag: nx.DiGraph) -> set[tuple[str, str]]:
    """Essential graph of a DAG by textbook rules, independent of bn.cpdag.

    Keep the skeleton, direct the arcs of unshielded colliders, then apply Meek's
    R1-R3 until nothing changes (R4 is not needed when starting from a DAG's pattern).
    Undirected edges are returned as both directions.
    """
    adj = {n: set(dag.predecessors(n)) | set(dag.successors(n)) for n in dag}
    directed: set[tuple[str, str]] = set()
    for c in dag:
        for a, b in combinations(sorted(dag.predecessors(c)), 2):
            if b not in adj[a]:
                directed |= {(a, c), (b, c)}
    undirected = {frozenset(e) for e in dag.to_undirected().edges} - {
        frozenset(e) for e in directed
    }

    def is_dir(a, b):
        return (a, b) in directed

    changed = True
    while changed:
        changed = False
        for e in list(undirected):
            for a, b in (tuple(e), tuple(e)[::-1]):
                if frozenset((a, b)) not in undirected:
                    continue
                r1 = any(is_dir(c, a) and b not in adj[c] for c in adj[a] if c != b)
                r2 = any(is_dir(a, c) and is_dir(c, b) for c in adj[a] & adj[b])
                r3 = any(
                    is_dir(c, b) and is_dir(d, b) and d not in adj[c]
                    for c, d in combinations(
                        [v for v in adj[a] & adj[b] if frozenset((a, v)) in undirected], 2
                    )
                )
                if r1 or r2 or r3:
                    undirected.discard(frozenset((a, b)))
                    directed.add((a, b))
                    changed = True
    return directed | {(a, b) for e in undirected for a, b in (tuple(e), tuple(e)[::-1])}


def random_network(
    seed: int, n_nodes: int = 12, max_parents: int = 3, max_levels: int = 4
) -> bn.DiscreteBN:
    """A random discrete network with Dirichlet(1) CPTs (nodes X0..X{n-1} in topological order)."""
    import numpy as np

    rng = np.random.default_rng(seed)
    names = [f"X{i}" for i in range(n_nodes)]
    levels = {n: [f"s{k}" for k in range(int(rng.integers(2, max_levels + 1)))] for n in names}
    parents, cpts = {}, {}
    for i, n in enumerate(names):
        k = int(rng.integers(0, min(i, max_parents) + 1))
        ps = tuple(sorted(rng.choice(i, size=k, replace=False).tolist())) if k else ()
        parents[n] = tuple(names[j] for j in ps)
        shape = [len(levels[p]) for p in parents[n]] + [len(levels[n])]
        cpts[n] = rng.dirichlet(np.ones(shape[-1]), size=int(np.prod(shape[:-1]))).reshape(shape)
    return bn.DiscreteBN(parents, levels, cpts)
