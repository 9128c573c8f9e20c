"""Every refusal of the Python API is the project's error, naming the argument and what was
expected: no numpy, pandas or zip() internals reach a user."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import bn
import search

BALANCE = "benchmarks/results/models/e1.json"
PAPER = "benchmarks/results/models/e1_paper.json"
ACTION = {"xOff_1": 0.01, "yOff_1": 0.0, "dropOff_1": 0.02}


@pytest.fixture(scope="module")
def models():
    return search.load_balance(BALANCE), search.load_model(PAPER)


#: (name, call on (balance, paper), the error type, words of its message)
PROBES = [
    ("p of 10**400", lambda b, _p: b.p({**ACTION, "xOff_1": 10**400}), search.InputError,
     "is not a number"),
    ("evidence as a list of names", lambda b, _p: b.p(ACTION, evidence=["onTop_1"]),
     search.InputError, "has no value"),
    ("query evidence as a list of names",
     lambda b, _p: search.predict(b, ACTION, search.Query(evidence=["onTop_1"])),
     search.InputError, "has no value"),
    ("a plan that is a list", lambda b, _p: b.p([0.01, 0.0, 0.02]), search.InputError,
     "must map each variable"),
    ("arrays of different lengths",
     lambda b, _p: b.answers({"xOff_1": [0.01, 0.02], "yOff_1": [0.0], "dropOff_1": [0.02] * 2}),
     search.InputError, "yOff_1 has 1 values but xOff_1 has 2"),
    ("p_of with too few columns", lambda _b, p: p.p_of(np.zeros((2, 1))), search.InputError,
     "expected (n, 3)"),
    ("p_of with an index out of range", lambda _b, p: p.p_of([[0, 0, 99]]), search.InputError,
     "dropOff_1 index 99"),
    ("fixed given as a number", lambda b, _p: b.answers(ACTION, fixed=[1]), search.InputError,
     "is not a name"),
    ("bn.read_csv levels as a list",
     lambda _b, _p: bn.read_csv("tests/bn/data/asia.codes.csv.gz", levels=["a"]), bn.DataError,
     "levels must map each column"),
    ("from_frame with a repeated column",
     lambda _b, _p: bn.DiscreteData.from_frame(pd.DataFrame([[1, 2]], columns=["a", "a"])),
     bn.DataError, "more than once"),
    ("from_frame of a list", lambda _b, _p: bn.DiscreteData.from_frame([[1, 2]]), bn.DataError,
     "needs a pandas DataFrame"),
    ("discretize a text column",
     lambda _b, _p: bn.discretize(pd.DataFrame({"a": ["x", "y", "z"] * 10}), 2),
     bn.BNError, "not numbers"),
]  # fmt: skip


@pytest.mark.parametrize(("name", "call", "error", "words"), PROBES, ids=[p[0] for p in PROBES])
def test_a_wrong_argument_is_the_projects_error(models, name, call, error, words):
    with pytest.raises(error) as info:
        call(*models)
    assert words in str(info.value), str(info.value)
    assert len(str(info.value)) < 300 and "\n" not in str(info.value)


def test_one_name_is_one_fixed_variable_and_a_series_is_a_plan(models):
    b, p = models
    one = b.answers(ACTION, fixed="xOff_1")
    assert one.p.shape == (1,)
    assert b.p(pd.Series(ACTION)) == b.p(ACTION)
    assert p.p(pd.Series(ACTION)) == p.p(ACTION)
    assert search.Query(fixed="xOff_1").fixed == ("xOff_1",)


def _test_frame():
    from tests.search.synth import stack_frame

    frame = stack_frame(60, 1, np.random.default_rng(9))
    frame.insert(0, "sample", np.arange(len(frame)))
    return frame


def test_evaluate_names_a_simulator_that_answers_nothing_or_nonsense(models):
    b, _ = models
    test = _test_frame()
    with pytest.raises(search.InputError, match="simulator must answer a pandas DataFrame"):
        search.evaluate(b, test, lambda frame: None)

    def nonsense(frame):
        return frame.assign(onTop_1=2)

    with pytest.raises(search.InputError, match="the simulator") as info:
        search.evaluate(b, test, nonsense)
    assert "test data set" not in str(info.value)
