"""Findings of the fourth adversarial pass: each a traceback or an unclear word before, now
one line naming the value and what was expected."""

from __future__ import annotations

import pytest
from typer.testing import CliRunner

import search
from search.balance.adapt import adapt_balance
from search.balance.synthetic import physics_model, towers
from search.cli import app
from tests.helpers import one_line

MODEL = "benchmarks/results/models/e2_3stack.json"


def run(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def three(tmp_path_factory):
    d = tmp_path_factory.mktemp("round4")
    towers(300, 3, seed=4).to_csv(d / "t3.csv", index=False)
    return d / "t3.csv"


@pytest.mark.parametrize("goal", ["onTop_4=1", "onTop_0=1"])
def test_a_goal_the_towers_do_not_have_is_one_line(three, tmp_path, goal):
    r = run("learn", three, "--kind", "balance", "--experiment", "e2", "--goal", goal, "--out",
            tmp_path / "m.json")  # fmt: skip
    assert "Traceback" not in r.output and r.exit_code == 2, r.output
    assert "onTop" in r.output.strip().splitlines()[-1]


@pytest.mark.parametrize("sd", ["1e-300", "1e300"])
def test_a_prior_strength_that_over_or_underflows_is_refused(three, tmp_path, sd):
    r = run("adapt", MODEL, three, "--prior-sd", sd, "--out", tmp_path / "a.json")
    one_line(r, "prior_sd must be in [1e-06, 1e+06]")
    with pytest.raises(search.InputError, match=r"prior_sd must be in \[1e-06, 1e\+06\]"):
        adapt_balance(physics_model(3), towers(50, 3, seed=1), prior_sd=float(sd))


def test_a_float_where_a_scene_is_expected_is_one_line():
    model = physics_model(3)
    with pytest.raises(search.InputError, match="expected a search.Scene"):
        model.for_scene(0.045)
    with pytest.raises(search.InputError, match="expected a search.Scene"):
        model.at(None, 0.045)
