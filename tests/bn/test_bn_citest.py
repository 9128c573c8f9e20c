import numpy as np
import pytest
from scipy.stats import chi2, chi2_contingency

import bn
from bn.citest import CountingTest, table_statistics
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


def _numpy_table(data, x, y, z):
    """Dense (Q, R, C) counts by numpy alone, the first conditioning variable fastest."""
    card = [data.n_levels(n) for n in data.names]
    code = np.zeros(data.n_rows, dtype=np.int64)
    stride = 1
    for j in z:
        code += data.column(j).astype(np.int64) * stride
        stride *= card[j]
    cell = (code * card[x] + data.column(x)) * card[y] + data.column(y)
    return np.bincount(cell, minlength=stride * card[x] * card[y]).reshape(stride, card[x], card[y])


@pytest.mark.parametrize("test", ["x2", "mi"])
def test_batched_kernel_equals_numpy_reference(test):
    # Skewed columns with unused declared levels: empty strata, empty rows and columns.
    rng = np.random.default_rng(11)
    cards = [2, 3, 5, 4, 3, 2, 6]
    n = 3_001  # not a multiple of the kernel's four table copies
    cols = [np.minimum(rng.geometric(0.6, n) - 1, c - 2) for c in cards]
    cols[1] = (cols[0] + cols[2]) % 3  # some dependence
    data = bn.DiscreteData(
        np.column_stack(cols), {f"V{i}": [str(k) for k in range(c)] for i, c in enumerate(cards)}
    )
    engine = CountingTest(data, test)
    tests = [(0, 1, ()), (1, 2, (0,)), (0, 2, (1,)), (2, 1, (0,)), (3, 4, (0, 1, 2, 5))]
    tests += [
        (int(a), int(b), tuple(int(v) for v in rest))
        for a, b, *rest in (rng.permutation(7)[: 2 + k % 4] for k in range(40))
    ]
    got = engine.statistics(tests)
    want = table_statistics([_numpy_table(data, x, y, z) for x, y, z in tests], test)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-9)
    assert engine.ntests == len(tests)
    # Tables are kept: the same batch again counts nothing new and gives the same answer.
    kept = dict(engine._joints)
    np.testing.assert_array_equal(engine.statistics(tests), got)
    assert engine._joints.keys() == kept.keys()
    for x, y, z in tests[:5]:
        np.testing.assert_array_equal(engine.table(x, y, z), _numpy_table(data, x, y, z))


def test_tables_too_large_to_count_densely_keep_observed_strata():
    rng = np.random.default_rng(5)
    cards = [40, 40, 40, 2, 3]
    n = 500
    data = bn.DiscreteData(
        np.column_stack([rng.integers(0, c, n) for c in cards]),
        {f"V{i}": [str(k) for k in range(c)] for i, c in enumerate(cards)},
    )
    engine = CountingTest(data, "x2")
    assert 40**3 * 2 * 3 > engine.dense_limit
    table = engine.table(3, 4, (0, 1, 2))
    assert table.shape[0] <= n and table.sum() == n
    dense = _numpy_table(data, 3, 4, (0, 1, 2))
    observed = dense[dense.sum(axis=(1, 2)) > 0]
    np.testing.assert_array_equal(table, observed)
    got = engine.statistics([(3, 4, (0, 1, 2)), (3, 4, (0,))])
    want = table_statistics([dense, _numpy_table(data, 3, 4, (0,))], "x2")
    np.testing.assert_allclose(got, want, rtol=1e-12)
    assert engine.df(3, 4, (0, 1, 2)) == 1 * 2 * 40**3


def test_threads_running_pc_stable_at_once_agree():
    from concurrent.futures import ThreadPoolExecutor

    data = ref_data("alarm")
    with ThreadPoolExecutor(2) as pool:
        a, b = pool.map(lambda _: bn.pc_stable(data), range(2))
    assert set(a.cpdag.edges) == set(b.cpdag.edges) and a.ntests == b.ntests


def test_a_batch_keeps_its_cached_tables_while_new_ones_evict_old_ones():
    rng = np.random.default_rng(2)
    data = bn.DiscreteData(rng.integers(0, 3, (500, 5)), {f"v{i}": list("abc") for i in range(5)})
    engine = CountingTest(data)
    engine.table_cache_cells = 100  # room for one 81-cell table
    engine.statistics([(0, 1, (2, 3))])
    tests = [(0, 1, (2, 3)), (0, 1, (2, 4)), (0, 1, (3, 4))]
    got = engine.statistics(tests)
    want = table_statistics([_numpy_table(data, x, y, z) for x, y, z in tests], "x2")
    np.testing.assert_allclose(got, want, rtol=1e-12)
    assert engine._joint_cells <= 3 * 81
