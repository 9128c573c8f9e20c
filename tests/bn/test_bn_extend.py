import networkx as nx
import pytest

import bn
from tests.bn.bnref import DATASETS, ref_dag, ref_data, true_cpdag


def _vstructures(g):
    out = set()
    for c in g:
        ps = sorted(g.predecessors(c))
        for i, a in enumerate(ps):
            for b in ps[i + 1 :]:
                if not g.has_edge(a, b) and not g.has_edge(b, a):
                    out.add((a, c, b))
    return out


@pytest.mark.parametrize("name", DATASETS)
def test_extension_of_learned_cpdag_is_consistent(name):
    res = bn.pc_stable(ref_data(name))
    dag = bn.cextend(res.cpdag)
    assert nx.is_directed_acyclic_graph(dag)
    skel = {frozenset(e) for e in res.cpdag.edges}
    assert {frozenset(e) for e in dag.edges} == skel
    for u, v in res.directed_arcs():
        assert dag.has_edge(u, v)
    # no v-structure is created or lost relative to the directed part of the CPDAG
    directed = nx.DiGraph(res.directed_arcs())
    expected = {v for v in _vstructures(directed) if not res.skeleton.has_edge(v[0], v[2])}
    assert expected
    assert _vstructures(dag) == expected


@pytest.mark.parametrize("name", DATASETS)
def test_extension_of_true_cpdag_is_in_the_class(name):
    dag = ref_dag(name)
    cp = nx.DiGraph(sorted(true_cpdag(dag)))
    ext = bn.cextend(cp)
    assert true_cpdag(ext) == true_cpdag(dag)


def test_undirected_four_cycle_has_no_extension():
    g = nx.DiGraph()
    for a, b in [("a", "b"), ("b", "c"), ("c", "d"), ("d", "a")]:
        g.add_edge(a, b)
        g.add_edge(b, a)
    with pytest.raises(bn.StructureError, match="no consistent extension"):
        bn.cextend(g)


def test_directed_cycle_has_no_extension():
    with pytest.raises(bn.StructureError, match="no consistent extension"):
        bn.cextend(nx.DiGraph([("a", "b"), ("b", "c"), ("c", "a")]))


def test_not_a_digraph():
    with pytest.raises(bn.StructureError, match="DiGraph"):
        bn.cextend(nx.Graph([("a", "b")]))
