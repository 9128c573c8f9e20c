import itertools
import zlib

import numpy as np
import pytest

import bn
from tests.bn.bnref import random_network, ref_dag, ref_data


@pytest.fixture(scope="module")
def asia():
    return bn.fit(ref_dag("asia"), ref_data("asia"), iss=1.0)


def _brute_force(model, event, evidence):
    nodes = list(model.nodes)
    num = den = 0.0
    for states in itertools.product(*[range(len(model.levels(n))) for n in nodes]):
        s = dict(zip(nodes, states, strict=True))
        p = 1.0
        for n in nodes:
            p *= model.cpt(n)[tuple(s[q] for q in model.parents(n)) + (s[n],)]
        if all(
            model.levels(v)[s[v]] in ([w] if isinstance(w, str) else w) for v, w in evidence.items()
        ):
            den += p
            if all(
                model.levels(v)[s[v]] in ([w] if isinstance(w, str) else w)
                for v, w in event.items()
            ):
                num += p
    return num / den


QUERIES = [
    ({"D": "yes"}, {}),
    ({"L": "yes"}, {"S": "yes"}),
    ({"T": "yes"}, {"X": "yes", "D": "yes"}),
    ({"B": "yes", "E": "no"}, {"A": "yes"}),
    ({"E": ["yes", "no"]}, {"D": "no"}),
    ({"S": "yes"}, {"X": ["yes"], "B": "no"}),
]


@pytest.mark.parametrize(("event", "evidence"), QUERIES)
def test_exact_query_equals_brute_force(asia, event, evidence):
    assert bn.exact_query(asia, event, evidence) == pytest.approx(
        _brute_force(asia, event, evidence), rel=1e-12
    )


@pytest.mark.parametrize(("event", "evidence"), QUERIES)
def test_logic_sampling_within_4_se_of_exact(asia, event, evidence):
    rng = np.random.default_rng(zlib.crc32((str(event) + str(evidence)).encode()))
    exact = bn.exact_query(asia, event, evidence)
    res = bn.logic_sampling(asia, event, evidence, n=400_000, rng=rng)
    se = np.sqrt(exact * (1 - exact) / res.n_accepted)
    assert abs(res.p - exact) <= 4 * se + 1e-12
    assert 0 < res.n_accepted <= res.n


def test_logic_sampling_grid_on_random_network():
    model = random_network(7)
    rng = np.random.default_rng(11)
    nodes = list(model.nodes)
    for i in range(12):
        target = nodes[-1 - i % 6]
        ev_var = nodes[i % 5]
        event = {target: 0}
        evidence = {} if ev_var == target else {ev_var: model.levels(ev_var)[1]}
        exact = bn.exact_query(model, event, evidence)
        res = bn.logic_sampling(model, event, evidence, n=200_000, rng=rng)
        se = np.sqrt(exact * (1 - exact) / res.n_accepted)
        assert abs(res.p - exact) <= 4 * se + 1e-12, (event, evidence, res.p, exact)


def test_exact_query_on_random_network_against_sampled_data():
    model = random_network(3)
    data = bn.sample(model, 300_000, np.random.default_rng(5))
    x, y = model.nodes[-1], model.nodes[-2]
    sel = data.column(y) == 1
    freq = np.mean(data.column(x)[sel] == 0)
    exact = bn.exact_query(model, {x: 0}, {y: 1})
    assert abs(freq - exact) <= 4 * np.sqrt(exact * (1 - exact) / sel.sum())


def test_sample_marginals_and_types(asia):
    data = bn.sample(asia, 200_000, np.random.default_rng(0))
    assert data.names == asia.column_order and data.n_rows == 200_000
    p = bn.exact_query(asia, {"S": "yes"})
    assert abs(np.mean(data.column("S") == 1) - p) < 4 * np.sqrt(p * (1 - p) / 200_000)
    # same seed, same data
    again = bn.sample(asia, 200_000, np.random.default_rng(0))
    np.testing.assert_array_equal(data.codes, again.codes)


def test_states_as_labels_or_codes(asia):
    a = bn.exact_query(asia, {"L": "yes"}, {"S": "yes"})
    b = bn.exact_query(asia, {"L": 1}, {"S": [1]})
    assert a == b


def test_default_n_as_bnlearn(asia):
    # nparams 18 -> 5000 * max(1, round(log10(18))) = 5000
    res = bn.logic_sampling(asia, {"D": "yes"}, rng=np.random.default_rng(1))
    assert res.n == 5000
    alarm = bn.fit(ref_dag("alarm"), ref_data("alarm"))
    assert alarm.nparams == 509
    res = bn.logic_sampling(alarm, {"HR": "HIGH"}, rng=np.random.default_rng(1))
    assert res.n == 15000


def test_impossible_evidence_is_an_error_not_zero():
    model = bn.DiscreteBN(
        {"A": (), "B": ("A",)},
        {"A": ["a", "b"], "B": ["x", "y"]},
        {"A": [1.0, 0.0], "B": [[0.5, 0.5], [0.5, 0.5]]},
    )
    with pytest.raises(bn.InferenceError, match="no sample out of 1000 matched the evidence"):
        bn.logic_sampling(model, {"B": "x"}, {"A": "b"}, n=1000, rng=np.random.default_rng(0))
    with pytest.raises(bn.InferenceError, match="probability zero"):
        bn.exact_query(model, {"B": "x"}, {"A": "b"})


@pytest.mark.parametrize(
    ("event", "evidence", "match"),
    [
        ({"Q": "yes"}, None, "unknown variable 'Q'"),
        ({"D": "maybe"}, None, "unknown state 'maybe' of 'D'"),
        ({"D": 2}, None, r"state code 2 of 'D' is outside 0 .. 1"),
        ({"D": True}, None, "boolean"),
        ({}, None, "at least one variable"),
        ({"D": []}, None, "no states"),
        ({"D": "yes"}, ["S"], "mapping"),
    ],
)
def test_bad_queries(asia, event, evidence, match):
    with pytest.raises(bn.InferenceError, match=match):
        bn.logic_sampling(asia, event, evidence, n=100, rng=np.random.default_rng(0))
    with pytest.raises(bn.InferenceError, match=match):
        bn.exact_query(asia, event, evidence)


def test_rng_required(asia):
    with pytest.raises(bn.InferenceError, match="rng"):
        bn.logic_sampling(asia, {"D": "yes"})
    with pytest.raises(bn.InferenceError, match="Generator"):
        bn.sample(asia, 10, 42)
