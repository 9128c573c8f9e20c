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
