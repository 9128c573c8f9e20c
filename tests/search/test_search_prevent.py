"""Algorithm 2 and the explanations: corrected values, fixed variables, evidence, sentences."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from search.core.errors import InputError
from search.paper.explain import change_sentence
from search.paper.prevention import prevent
from tests.search.models import midpoint_values


def _off_centre_values(model, state, rng):
    """A continuous point inside ``state`` but not at its midpoint."""
    out = {}
    for i, (n, k) in enumerate(zip(model.space.names, state, strict=True)):
        lo, hi = model.space.edges[i][k], model.space.edges[i][k + 1]
        out[n] = float(lo + (hi - lo) * rng.uniform(0.2, 0.8))
    return out


def test_corrected_values_move_only_changed_variables(e1_model):
    rng = np.random.default_rng(0)
    p = e1_model.success_grid()
    for state in itertools.product(*map(range, e1_model.space.shape)):
        vals = _off_centre_values(e1_model, state, rng)
        c = prevent(e1_model, vals, epsilon=0.8)
        assert c.p_current == p[state]
        if p[state] > 0.8:
            assert c.solution_intervals is None and c.changed == () and c.corrected == vals
            continue
        sol = c.solution_state if c.solution_state is not None else state
        assert e1_model.space.state_of(c.corrected) == sol
        assert c.p_solution == p[sol]
        for i, n in enumerate(e1_model.space.names):
            if n in c.changed:
                assert c.corrected[n] == e1_model.space.midpoints[i][sol[i]]
            else:
                assert c.corrected[n] == vals[n]


def test_fixed_variables_never_change(tower_model):
    fixed = ["xOff_1", "yOff_1", "dropOff_1"]
    p = tower_model.success_grid({"onTop_1": "1"})
    eps = float(np.quantile(p, 0.8))
    n_changed = 0
    for state in itertools.product(*map(range, tower_model.space.shape)):
        vals = midpoint_values(tower_model, state)
        c = prevent(tower_model, vals, epsilon=eps, fixed=fixed, evidence={"onTop_1": "1"})
        assert c.p_current == p[state]
        for n in fixed:
            assert c.corrected[n] == vals[n]
            assert n not in c.changed
        n_changed += bool(c.changed)
    assert n_changed > 100  # the property was exercised, not vacuous


def test_explanations_name_cube_and_direction(tower_model):
    # Find a state whose correction moves exactly one variable and check its sentence.
    p = tower_model.success_grid()
    eps = float(np.quantile(p, 0.9))
    seen = set()
    for state in itertools.product(*map(range, tower_model.space.shape)):
        c = prevent(tower_model, midpoint_values(tower_model, state), epsilon=eps)
        if len(c.changed) != 1 or not c.reached:
            continue
        (name,) = c.changed
        i = tower_model.space.position(name)
        kind, cube = name.split("_")
        higher = state[i] > c.solution_state[i]
        ordinal = {"1": "first", "2": "second", "3": "third"}[cube]
        words = {
            ("xOff", True): "right",
            ("xOff", False): "left",
            ("yOff", True): "+y",
            ("yOff", False): "-y",
            ("dropOff", True): "too high",
            ("dropOff", False): "too low",
        }
        (sentence,) = c.explanation
        assert sentence.startswith(f"The {ordinal} cube was")
        assert words[kind, higher] in sentence
        assert (
            f"{name} in {c.input_intervals[name]} instead of {c.solution_intervals[name]}"
            in sentence
        )
        seen.add((kind, higher))
    assert len(seen) >= 3


@pytest.mark.parametrize(
    ("name", "too_high", "want"),
    [
        ("xOff_1", True, "The first cube was stacked too far to the right (+x)"),
        ("xOff_2", False, "The second cube was stacked too far to the left (-x)"),
        ("yOff_3", True, "The third cube was stacked too far in +y"),
        ("yOff_1", False, "The first cube was stacked too far in -y"),
        ("dropOff_1", True, "The first cube was dropped from too high"),
        ("dropOff_2", False, "The second cube was dropped from too low"),
        ("speed", True, "speed was in"),
    ],
)
def test_change_sentence(name, too_high, want):
    s = change_sentence(name, "(a,b]", "(c,d]", too_high)
    assert s.startswith(want)
    assert "(a,b] instead of (c,d]" in s


def test_unreachable_is_said_not_silent(e1_model):
    eps = float(e1_model.success_grid().max())
    vals = midpoint_values(e1_model, (0, 0, 0))
    c = prevent(e1_model, vals, epsilon=eps)
    assert not c.reached
    assert c.explanation[0].startswith("No reachable state has P(onTop_1 = 1) >")
    assert c.p_solution == pytest.approx(eps)
    assert c.to_json()["solution_intervals"] is not None


def test_logic_method_reports_samples(e1_model):
    p = e1_model.success_grid()
    state = tuple(int(k) for k in np.argwhere(p < 0.5)[0])
    c = prevent(
        e1_model,
        midpoint_values(e1_model, state),
        method="logic",
        n_samples=60_000,
        rng=np.random.default_rng(1),
    )
    assert c.method == "logic" and c.n_samples == 60_000
    assert abs(c.p_current - p[state]) < 0.1


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"epsilon": 0}, "epsilon=0 is not in the open interval"),
        ({"epsilon": 1.2}, "epsilon=1.2 is not in the open interval"),
        ({"fixed": ["zOff_1"]}, "unknown variable"),
        ({"evidence": {"xOff_1": "1"}}, "treatment"),
        ({"tie_break": "random"}, "unknown tie-break"),
        ({"method": "magic"}, "unknown method"),
        ({"method": "logic"}, "rng"),
    ],
)
def test_bad_options(e1_model, kwargs, match):
    with pytest.raises(InputError, match=match):
        prevent(e1_model, midpoint_values(e1_model, (0, 0, 0)), **kwargs)


@pytest.mark.parametrize(
    ("values", "match"),
    [
        ({"xOff_1": 0.0, "yOff_1": 0.0}, "missing value"),
        ({"xOff_1": 0.0, "yOff_1": 0.0, "dropOff_1": 0.01, "zOff_1": 1}, "unknown variable"),
        ({"xOff_1": "abc", "yOff_1": 0.0, "dropOff_1": 0.01}, "not a number"),
        ({"xOff_1": "nan", "yOff_1": 0.0, "dropOff_1": 0.01}, "not a finite"),
    ],
)
def test_bad_values(e1_model, values, match):
    with pytest.raises(InputError, match=match):
        prevent(e1_model, values)


def _paper_tower():
    """A tower whose third cube falls when the offsets to the right add up (paper Table 6).

    Intervals as the paper's Table 5; cube 1 alone falls only from x5.
    """
    import bn
    from search.core.goal import Goal
    from search.paper.model import CorrectionModel

    xy5, xy3, z3 = (
        [-0.03, -0.014, -0.004, 0.004, 0.014, 0.03],
        [-0.03, -0.007, 0.007, 0.03],
        [0.005, 0.019, 0.036, 0.1],
    )
    edges = {}
    for i in (1, 2, 3):
        edges |= {
            f"xOff_{i}": xy5 if i < 3 else xy3,
            f"yOff_{i}": xy5 if i < 3 else xy3,
            f"dropOff_{i}": z3,
        }
    disc = bn.Discretizer(edges)
    treatments = list(edges)
    parents = dict.fromkeys(treatments, ())
    parents |= {
        "onTop_1": ("xOff_1", "yOff_1", "dropOff_1"),
        "onTop_2": ("onTop_1",),
        "onTop_3": ("xOff_1", "xOff_2", "xOff_3", "onTop_2"),
    }
    levels = {t: disc.labels(t) for t in treatments} | dict.fromkeys(
        ("onTop_1", "onTop_2", "onTop_3"), ("0", "1")
    )
    cpts = {t: np.full(len(levels[t]), 1 / len(levels[t])) for t in treatments}
    cpts["onTop_1"] = np.broadcast_to([0.05, 0.95], (5, 5, 3, 2)).copy()
    cpts["onTop_2"] = np.array([[1.0, 0.0], [0.05, 0.95]])
    top3 = np.zeros((5, 5, 3, 2, 2))
    for i1, i2, i3 in itertools.product(range(5), range(5), range(3)):
        fall = i1 == 4 or (i1 - 2) + (i2 - 2) + (i3 - 1) >= 3
        top3[i1, i2, i3, 0] = [1.0, 0.0]
        top3[i1, i2, i3, 1] = [0.6, 0.4] if fall else [0.03, 0.97]
    cpts["onTop_3"] = top3
    return CorrectionModel(bn.DiscreteBN(parents, levels, cpts), disc, treatments, Goal("onTop_3"))


def test_paper_table6_examples():
    model = _paper_tower()
    # Example 1: the first cube too far right; the tower only falls later.
    ex1 = {
        "xOff_1": 0.02,
        "yOff_1": 0.0,
        "dropOff_1": 0.01,
        "xOff_2": 0.0,
        "yOff_2": 0.0,
        "dropOff_2": 0.01,
        "xOff_3": 0.0,
        "yOff_3": 0.0,
        "dropOff_3": 0.01,
    }
    c = prevent(model, ex1)
    assert c.p_current < 0.8 < c.p_solution
    assert c.changed == ("xOff_1",)
    assert (
        c.input_intervals["xOff_1"] == "(0.014,0.03]"
        and c.solution_intervals["xOff_1"] == "(0.004,0.014]"
    )
    assert c.corrected["xOff_1"] == pytest.approx(0.009)
    assert c.explanation == [
        "The first cube was stacked too far to the right (+x): "
        "xOff_1 in (0.014,0.03] instead of (0.004,0.014]."
    ]
    # Example 2: every cube a little to the right; each alone is fine, together they fall,
    # and the first found fix moves the first cube.
    ex2 = {
        k: (0.01 if k.startswith("xOff") else -0.01 if k.startswith("yOff") else 0.01) for k in ex1
    }
    c = prevent(model, ex2)
    assert c.p_current < 0.8 < c.p_solution
    assert c.changed == ("xOff_1",)
    assert c.explanation[0].startswith("The first cube was stacked too far to the right")
    # Online, after cube 1 was placed and stands: the correction must move a later cube.
    c = prevent(model, ex2, fixed=["xOff_1", "yOff_1", "dropOff_1"], evidence={"onTop_1": "1"})
    assert c.changed == ("xOff_2",)
    assert c.explanation[0].startswith("The second cube was stacked too far to the right")
