import numpy as np
import pandas as pd
import pytest

import bn


def test_type7_breaks_and_bnlearn_intervals():
    x = np.array([1.0, 2, 3, 4, 5, 6, 7, 8, 9, 10])
    d = bn.discretize({"x": x}, 3)
    # R: quantile(1:10, c(0, 1/3, 2/3, 1), type = 7) = 1, 4, 7, 10
    np.testing.assert_allclose(d.edges("x"), [1, 4, 7, 10], rtol=1e-15)
    assert d.labels("x") == ("[1,4]", "(4,7]", "(7,10]")
    np.testing.assert_array_equal(d.interval_index("x", [1, 4, 4.0001, 7, 10]), [0, 0, 1, 1, 2])
    # beyond the training range: end intervals
    np.testing.assert_array_equal(d.interval_index("x", [-100, 1e9]), [0, 2])
    assert d.midpoint("x", 1) == 5.5
    assert d.label("x", 2) == "(7,10]"
    assert d.n_intervals("x") == 3


def test_quantiles_match_the_r_formula():
    rng = np.random.default_rng(0)
    x = rng.normal(size=1001)
    e = bn.discretize({"x": x}, {"x": 5}).edges("x")
    s = np.sort(x)
    for k, p in enumerate(np.arange(6) * 0.2):
        h = (len(x) - 1) * min(p, 1.0)
        lo, hi = int(np.floor(h)), int(np.ceil(h))
        want = (1 - (h - lo)) * s[lo] + (h - lo) * s[hi]
        assert e[k] == pytest.approx(want, rel=1e-15)
    # about a fifth of the training values in each interval
    counts = np.bincount(bn.discretize({"x": x}, 5).interval_index("x", x))
    assert counts.min() >= 199 and counts.max() <= 202


def test_transform_and_json_round_trip():
    rng = np.random.default_rng(1)
    frame = pd.DataFrame(
        {"a": rng.uniform(size=200), "b": rng.uniform(size=200), "ok": rng.integers(0, 2, 200)}
    )
    d = bn.discretize(frame[["a", "b"]], {"a": 5, "b": 3})
    data = d.transform(frame)
    assert data.names == ("a", "b", "ok")
    assert data.levels("a") == d.labels("a") and data.n_levels("b") == 3
    np.testing.assert_array_equal(data.column("a"), d.interval_index("a", frame["a"]))
    d2 = bn.Discretizer.from_json(d.to_json())
    assert d2 == d
    np.testing.assert_array_equal(d2.edges("a"), d.edges("a"))
    assert bn.Discretizer.from_dict(d.to_dict()) == d


def test_errors():
    with pytest.raises(bn.DiscretizationError, match="zero-length"):
        bn.discretize({"x": np.r_[np.zeros(90), np.arange(10)]}, 4)
    with pytest.raises(bn.DiscretizationError, match="NaN"):
        bn.discretize({"x": [1.0, np.nan, 2.0, 3.0]}, 2)
    with pytest.raises(bn.DiscretizationError, match="integer >= 2"):
        bn.discretize({"x": [1.0, 2.0, 3.0]}, 1)
    with pytest.raises(bn.DiscretizationError, match="missing"):
        bn.discretize({"x": [1.0, 2.0], "y": [1.0, 2.0]}, {"x": 2})
    d = bn.discretize({"x": np.arange(10.0)}, 2)
    with pytest.raises(bn.DiscretizationError, match="unknown variable 'y'"):
        d.edges("y")
    with pytest.raises(bn.DiscretizationError, match="out of range"):
        d.midpoint("x", 2)
    with pytest.raises(bn.DiscretizationError, match="not in the data"):
        d.transform({"z": [1.0]})
    with pytest.raises(bn.DiscretizationError, match="format"):
        bn.Discretizer.from_dict({"format": "other"})
    with pytest.raises(bn.DiscretizationError, match="not valid JSON"):
        bn.Discretizer.from_json("{oops")


def test_interval_method_has_equal_widths_as_bnlearn():
    x = np.array([0.0, 0.5, 1.0, 7.0, 10.0])
    d = bn.discretize({"x": x}, 4, method="interval")
    # R: discretize(data.frame(x), method = "interval", breaks = 4) cuts at 2.5, 5, 7.5
    np.testing.assert_allclose(d.edges("x"), [0, 2.5, 5, 7.5, 10], rtol=1e-15)
    assert d.method("x") == "interval"
    np.testing.assert_array_equal(d.interval_index("x", x), [0, 0, 0, 2, 3])


def _entropy_of_cut(x, y, edges):
    idx = np.searchsorted(edges[1:-1], x, side="left")
    total = 0.0
    for j in range(len(edges) - 1):
        labels = y[idx == j]
        if labels.size:
            _, c = np.unique(labels, return_counts=True)
            total -= float(np.sum(c * np.log(c / labels.size)))
    return total


@pytest.mark.parametrize("seed", range(6))
def test_supervised_breaks_are_the_best_cut_by_brute_force(seed):
    from itertools import combinations

    rng = np.random.default_rng(seed)
    x = rng.uniform(-1, 1, 300)
    # an outcome with edges at -0.5 and 0.3 plus noise, and three classes
    y = np.where(x < -0.5, 0, np.where(x < 0.3, 1, 2))
    flip = rng.random(300) < 0.15
    y[flip] = rng.integers(0, 3, int(flip.sum()))
    m, k = 12, 3
    got = bn.supervised_breaks(x, y, k, candidates=m)
    cand = np.unique(bn.quantile_breaks(x, m)[1:-1])
    best = min(
        _entropy_of_cut(x, y, np.array([x.min(), *c, x.max()])) for c in combinations(cand, k - 1)
    )
    assert _entropy_of_cut(x, y, got) == pytest.approx(best, rel=1e-12, abs=1e-9)
    assert got[0] == x.min() and got[-1] == x.max() and len(got) == k + 1
    assert set(got[1:-1]) <= set(cand)


def test_supervised_breaks_find_the_edges_of_a_clean_outcome():
    x = np.linspace(-0.03, 0.03, 6001)
    y = (np.abs(x) < 0.025).astype(int)  # a cube stays iff its centre is over the face
    d = bn.discretize({"x": x}, 3, method="supervised", target=y, candidates=600)
    np.testing.assert_allclose(d.edges("x")[1:-1], [-0.025, 0.025], atol=1.1e-4)
    ok = y[d.interval_index("x", x) == 1]
    assert ok.mean() == 1.0


def test_supervised_method_is_saved_and_its_errors_are_one_line():
    x = np.linspace(0, 1, 50)
    d = bn.discretize(
        {"a": x, "b": x},
        {"a": 3, "b": 2},
        {"a": "supervised", "b": "quantile"},
        target=(x > 0.5).astype(int),
        candidates=10,
    )
    back = bn.Discretizer.from_dict(d.to_dict())
    assert back == d and back.method("a") == "supervised" and back.method("b") == "quantile"
    with pytest.raises(bn.DiscretizationError, match="needs a target"):
        bn.discretize({"a": x}, 3, method="supervised")
    with pytest.raises(bn.DiscretizationError, match="method must be one of"):
        bn.discretize({"a": x}, 3, method="magic")
    with pytest.raises(bn.DiscretizationError, match="candidate breaks"):
        bn.discretize({"a": x}, 8, method="supervised", target=x > 0.5, candidates=4)
