import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import bn
from tests.bn.bnref import ref_data, ref_json


@pytest.mark.parametrize(
    ("name", "file"),
    [("asia", "asia.fit-bayes-iss1.json"), ("alarm", "alarm.fit-bayes-iss10.json")],
)
def test_bdeu_cpts_equal_bnlearn(name, file):
    ref = ref_json(file)
    model = bn.fit(bn.parse_modelstring(ref["modelstring"]), ref_data(name), iss=ref["iss"])
    assert model.nparams == ref["nparams"]
    assert set(model.nodes) == set(ref["cpts"])
    for node, c in ref["cpts"].items():
        assert set(model.parents(node)) == set(c["parents"])
        assert list(model.levels(node)) == c["states"]
        # bnlearn: column-major, node fastest, then parents in its listed order
        arr = np.array(c["prob"]).reshape(c["dim"], order="F")
        perm = [1 + c["parents"].index(p) for p in model.parents(node)] + [0]
        np.testing.assert_allclose(model.cpt(node), np.transpose(arr, perm), rtol=1e-12, atol=0)


def test_formula_and_unseen_configuration_uniform():
    # B never observed with A = 'z' (a declared, unused level)
    codes = np.array([[0, 0], [0, 1], [0, 1], [1, 0]])
    data = bn.DiscreteData(codes, {"A": ["x", "y", "z"], "B": ["u", "v"]})
    m = bn.fit(nx.DiGraph([("A", "B")]), data, iss=3.0)
    r, q = 2, 3
    a = 3.0
    cpt = m.cpt("B")
    assert cpt.shape == (3, 2)
    assert cpt[0, 1] == pytest.approx((2 + a / (r * q)) / (3 + a / q), rel=1e-15)
    np.testing.assert_allclose(cpt[2], [0.5, 0.5], rtol=1e-15)
    np.testing.assert_allclose(m.cpt("A"), [(3 + 1) / 7, (1 + 1) / 7, 1 / 7], rtol=1e-15)


def test_nodes_topological_and_parents_in_column_order():
    data = ref_data("asia")
    m = bn.fit(bn.parse_modelstring("[A][S][B|S][L|S][T|A][E|T:L][D|B:E][X|E]"), data)
    pos = {n: i for i, n in enumerate(m.nodes)}
    for n in m.nodes:
        assert all(pos[p] < pos[n] for p in m.parents(n))
    assert m.parents("E") == ("T", "L")  # data order A S T L B E X D
    assert m.cpt("E").shape == (2, 2, 2)


@st.composite
def data_and_dag(draw):
    n = draw(st.integers(2, 5))
    cards = [draw(st.integers(2, 4)) for _ in range(n)]
    rows = draw(st.integers(0, 60))
    codes = np.array(
        [[draw(st.integers(0, c - 1)) for c in cards] for _ in range(rows)], dtype=np.int64
    ).reshape(rows, n)
    names = [f"V{i}" for i in range(n)]
    g = nx.DiGraph()
    g.add_nodes_from(names)
    for i in range(n):
        for j in range(i + 1, n):
            if draw(st.booleans()):
                g.add_edge(names[i], names[j])
    iss = draw(st.floats(0.01, 50))
    return (
        bn.DiscreteData(
            codes, {v: [str(k) for k in range(c)] for v, c in zip(names, cards, strict=True)}
        ),
        g,
        iss,
    )


@settings(max_examples=50, deadline=None)
@given(data_and_dag())
def test_cpt_columns_sum_to_one(args):
    data, dag, iss = args
    m = bn.fit(dag, data, iss=iss)
    for node in m.nodes:
        cpt = m.cpt(node)
        assert cpt.shape == tuple(len(m.levels(p)) for p in m.parents(node)) + (
            len(m.levels(node)),
        )
        np.testing.assert_allclose(cpt.sum(axis=-1), 1.0, rtol=0, atol=1e-12)
        assert (cpt > 0).all()


def test_errors():
    data = ref_data("learning.test")
    with pytest.raises(bn.StructureError, match="partially directed"):
        bn.fit(nx.DiGraph([("A", "B"), ("B", "A"), ("C", "D"), ("E", "F")]), data)
    cyclic = nx.DiGraph([("A", "B"), ("B", "C"), ("C", "A")])
    cyclic.add_nodes_from("DEF")
    with pytest.raises(bn.StructureError, match="cyclic: A -> B -> C -> A"):
        bn.fit(cyclic, data)
    partial = nx.DiGraph([("A", "B")])
    with pytest.raises(bn.StructureError, match=r"only in data \['C', 'D', 'E', 'F'\]"):
        bn.fit(partial, data)
    full = bn.parse_modelstring("[A][C][F][B|A][D|A:C][E|B:F]")
    with pytest.raises(bn.DataError, match="iss must be a positive number"):
        bn.fit(full, data, iss=0)
    with pytest.raises(bn.StructureError, match="DiGraph"):
        bn.fit(nx.Graph(), data)


def test_model_rejects_bad_cpts():
    with pytest.raises(bn.StructureError, match="does not sum to 1"):
        bn.DiscreteBN({"A": ()}, {"A": ["a", "b"]}, {"A": [0.3, 0.3]})
    with pytest.raises(bn.StructureError, match=r"shape \(3,\); expected \(2,\)"):
        bn.DiscreteBN({"A": ()}, {"A": ["a", "b"]}, {"A": [0.3, 0.3, 0.4]})
    with pytest.raises(bn.StructureError, match="unknown node 'Q'"):
        bn.DiscreteBN({"A": ()}, {"A": ["a", "b"]}, {"A": [0.5, 0.5]}).cpt("Q")
