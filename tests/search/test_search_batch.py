"""Vectorised table answers equal the one-action lookup, row by row."""

import numpy as np

import search
from search.paper.batch import table_answers


def test_table_answers_equal_lookup_for_every_row(tower_model):
    table = search.build_table(tower_model, epsilon=0.8)
    names = table.space.names
    rng = np.random.default_rng(0)
    n = 400
    vals = {
        t: rng.uniform(-0.04, 0.04, n) if not t.startswith("dropOff") else rng.uniform(0.0, 0.11, n)
        for t in names
    }
    i = table.space.position(names[0])
    vals[names[0]][:5] = table.space.edges[i][1]  # exactly on a break: the lower interval
    ans = table_answers(table, vals, clip=True)  # some values lie outside the ranges
    assert ans.needs.any() and (~ans.needs).any()
    for row in range(n):
        c = table.lookup({t: vals[t][row] for t in names}, clip=True)
        assert ans.p[row] == c.p_current
        assert bool(ans.needs[row]) == c.needs_correction
        assert bool(ans.reached[row]) == c.reached
        assert tuple(t for t, ch in zip(names, ans.changed[row], strict=True) if ch) == c.changed
        for t in names:
            assert ans.corrected[t][row] == c.corrected[t]


def test_table_answers_refuse_what_one_action_refuses(tower_model):
    import pytest

    table = search.build_table(tower_model, epsilon=0.8)
    names = table.space.names
    vals = {t: np.zeros(3) + (0.01 if t.startswith("dropOff") else 0.0) for t in names}
    nan = {**vals, names[0]: np.array([0.0, np.nan, 0.0])}
    with pytest.raises(search.InputError, match=rf"row 2: {names[0]}=nan is not a finite"):
        table_answers(table, nan, clip=True)  # clipping would have kept the NaN
    with pytest.raises(search.InputError, match=r"missing value\(s\) for"):
        table_answers(table, {t: v for t, v in vals.items() if t != names[-1]})
    with pytest.raises(search.InputError, match=r"unknown variable\(s\) \['onTop_3'\]"):
        table_answers(table, {**vals, "onTop_3": np.ones(3)})
    far = {**vals, names[0]: np.array([0.0, 0.0, 0.5])}
    with pytest.raises(search.RangeError, match=rf"row 3: {names[0]}=0.5 is outside its range"):
        table_answers(table, far)
