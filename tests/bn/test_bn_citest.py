import numpy as np
import pytest
from scipy.stats import chi2, chi2_contingency

import bn
from tests.bn.bnref import ref_data, ref_json


def test_x2_matches_bnlearn_citest():
    data = ref_data("alarm")
    results = ref_json("alarm.citest-x2.json")["results"]
    assert results
    for r in results:
        got = bn.ci_test(data, r["x"], r["y"], r["z"], test="x2")
        assert got.statistic == pytest.approx(r["statistic"], rel=1e-9)
        assert got.df == r["df"]
        assert got.p_value == pytest.approx(r["p.value"], rel=1e-9, abs=1e-300)
        assert got.independent(0.05) == (r["p.value"] > 0.05)


def _random_data(rng, n, cards):
    codes = np.column_stack([rng.integers(0, c, n) for c in cards])
    return bn.DiscreteData(
        codes, {f"V{i}": [str(k) for k in range(c)] for i, c in enumerate(cards)}
    )


def test_marginal_x2_and_g2_equal_scipy():
    rng = np.random.default_rng(3)
    data = _random_data(rng, 500, [3, 4])
    table = np.zeros((3, 4))
    np.add.at(table, (data.column("V0"), data.column("V1")), 1)
    x2, p, df, _ = chi2_contingency(table, correction=False)
    got = bn.ci_test(data, "V0", "V1")
    assert got.statistic == pytest.approx(x2, rel=1e-12)
    assert got.df == df == 6
    assert got.p_value == pytest.approx(p, rel=1e-10)
    g2, pg, _, _ = chi2_contingency(table, correction=False, lambda_="log-likelihood")
    got = bn.ci_test(data, "V0", "V1", test="mi")
    assert got.statistic == pytest.approx(g2, rel=1e-12)
    assert got.p_value == pytest.approx(pg, rel=1e-10)


def test_conditional_statistic_is_sum_over_strata_and_df_uses_declared_levels():
    rng = np.random.default_rng(4)
    n = 400
    z = rng.integers(0, 3, n)  # level 3 of 4 declared never occurs
    x = (z + rng.integers(0, 2, n)) % 3
    y = rng.integers(0, 2, n)
    data = bn.DiscreteData(
        np.column_stack([x, y, z]),
        {"X": ["a", "b", "c"], "Y": ["u", "v"], "Z": ["0", "1", "2", "3"]},
    )
    expected = 0.0
    for k in range(3):
        sel = z == k
        t = np.zeros((3, 2))
        np.add.at(t, (x[sel], y[sel]), 1)
        t = t[t.sum(1) > 0][:, t.sum(0) > 0]
        expected += chi2_contingency(t, correction=False)[0]
    got = bn.ci_test(data, "X", "Y", ["Z"])
    assert got.statistic == pytest.approx(expected, rel=1e-12)
    assert got.df == (3 - 1) * (2 - 1) * 4
    assert got.p_value == pytest.approx(chi2.sf(expected, 8), rel=1e-10)


def test_symmetric_in_x_and_y():
    data = ref_data("asia")
    a = bn.ci_test(data, "S", "D", ["B"])
    b = bn.ci_test(data, "D", "S", ["B"])
    assert a.statistic == pytest.approx(b.statistic, rel=1e-13)
    assert a.df == b.df


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (("A", "A", ()), "must differ"),
        (("A", "B", ("A",)), "contains the tested"),
        (("A", "B", ("C", "C")), "duplicates"),
        (("A", "nope", ()), "unknown variable 'nope'"),
    ],
)
def test_bad_arguments(args, match):
    data = ref_data("learning.test")
    with pytest.raises(bn.DataError, match=match):
        bn.ci_test(data, *args)


def test_unknown_test_name():
    with pytest.raises(bn.DataError, match="unknown test 'g2'; known"):
        bn.ci_test(ref_data("learning.test"), "A", "B", test="g2")
