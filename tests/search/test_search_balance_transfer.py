"""The committed 3-cube model answers towers of any height through every query command and the
Python API: predictions, corrections (one and many) and explanations that name the level and
the cubes, for 4 to 10 cubes and another cube size."""

from __future__ import annotations

import json
import re

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

import search
from bn.logistic import LogisticCause, and_probability
from search.cli import app

MODEL = "benchmarks/results/models/e2_3stack.json"


def plan(n_cubes: int, lean: float | None = None) -> dict[str, float]:
    """Every cube above the first ``lean`` m further in +x than the one below (default: the
    centre of mass of cubes 2..N about 23.5 mm over cube 1, near its edge)."""
    lean = 0.047 / n_cubes if lean is None else lean
    out = {}
    for i in range(1, n_cubes + 1):
        out |= {f"xOff_{i}": 0.0 if i == 1 else lean, f"yOff_{i}": 0.0, f"dropOff_{i}": 0.01}
    return out


def run(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


@pytest.mark.parametrize("n_cubes", [4, 5, 6, 10])
def test_explain_names_the_level_and_the_cubes_of_any_height(n_cubes):
    values = plan(n_cubes)
    force = ["--force"] if n_cubes >= 8 else []  # measured outside what the model answers
    r = run("explain", MODEL, *(f"{k}={v}" for k, v in values.items()), "--json", *force)
    assert r.exit_code == 0, r.output
    words = json.loads(r.stdout)["explanation"]
    top = int(re.search(r"the centre of mass of cubes 2-(\d+) overhangs cube 1", words)[1])
    assert n_cubes - 1 <= top <= n_cubes  # the stage where it most likely falls first
    assert f"P(onTop_{n_cubes})" in words


def test_the_python_api_answers_a_ten_cube_tower():
    model = search.load_source(MODEL)
    values = plan(10)
    forced = search.Query(force=True)  # 10 cubes: measured outside what the model answers
    with pytest.raises(search.InputError, match="towers of 10 cubes are outside"):
        search.correct(model, values)
    answer = search.correct(model, values, forced)
    assert answer.needs_correction and answer.p_solution > answer.target
    assert search.predict(model, answer.corrected, forced).p > answer.target
    frame = pd.DataFrame([values, plan(10, lean=0.0)])
    many = search.correct_many(model, frame, forced)
    assert many["changed"].tolist()[1] == "" and many["changed"].tolist()[0] != ""


def test_correct_input_answers_plans_of_another_height_and_cube(tmp_path):
    rows = [plan(5), plan(5, lean=0.0), plan(5, lean=0.008)]
    pd.DataFrame(rows).to_csv(tmp_path / "plans.csv", index=False)
    out = {}
    for size in ("0.05", "0.045"):
        path = tmp_path / f"fixed-{size}.csv"
        r = run("correct", MODEL, "--input", tmp_path / "plans.csv", "--out", path,
                "--cube-size", size)  # fmt: skip
        assert r.exit_code == 0, r.output
        out[size] = pd.read_csv(path)
    assert len(out["0.05"]) == 3 and "p_current" in out["0.05"].columns
    # a smaller cube's edge is nearer: no plan is likelier to stand on it, the leaning one less
    small, large = out["0.045"]["p_current"], out["0.05"]["p_current"]
    assert (small <= large + 1e-12).all() and small[2] < 0.5 < large[2]  # 0.21 and 0.97


def test_the_and_of_many_causes_takes_any_number_of_parents():
    causes = [LogisticCause(f"c{i}", (f"|a{i}|",), (8.0, -10.0)) for i in range(100)]
    values = {f"|a{i}|": np.zeros(3) for i in range(100)}
    p = and_probability(causes, values)
    assert p.shape == (3,) and np.allclose(p, (1 / (1 + np.exp(-8.0))) ** 100)
