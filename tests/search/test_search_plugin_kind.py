"""A kind is a plug-in: a third kind of model, in the test suite only (its own package,
:mod:`tests.search.toykind`, and one registry entry), runs every command with real answers,
with nothing of the command line, the query engine or the closed loop told about it."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from search import kinds
from search.cli import app
from tests.helpers import one_line
from tests.search.toykind import ENTRY
from tests.search.toykind.model import ToyModel

ROOT = Path(__file__).resolve().parents[2]
runner = CliRunner()
PLAN = ["xOff_1=0.02", "yOff_1=0.01", "dropOff_1=0.03", "xOff_2=0.015", "yOff_2=0",
        "dropOff_2=0.02", "xOff_3=0.01", "yOff_3=0", "dropOff_3=0.01"]  # fmt: skip


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def toy(tmp_path_factory):
    from mjxstack.rollout import app as rollout

    d = tmp_path_factory.mktemp("toy-kind")
    for name, n, seed in (("train", 400, 21), ("test", 150, 22)):
        r = runner.invoke(rollout, ["--experiment", "e2", "--n", str(n), "--seed", str(seed),
                                    "--backend", "native", "--out", str(d / name)])  # fmt: skip
        assert r.exit_code == 0, r.output
    kinds.register(ENTRY)
    try:
        r = run("learn", d / "train", "--experiment", "e2", "--kind", "toy", "--out",
                d / "toy.json", "--epsilon", "0.5", "--json")  # fmt: skip
        assert r.exit_code == 0, r.output
        yield d, json.loads(r.stdout.strip().splitlines()[-1])
    finally:
        kinds.unregister("toy")


def _model(d) -> ToyModel:
    return ToyModel.from_json(json.loads((d / "toy.json").read_text()), "toy")


def test_learn_fits_the_toy_model_and_the_file_loads_as_its_kind(toy):
    d, record = toy
    import search

    model = search.load_source(d / "toy.json")
    assert model.kind == "toy" and model.n_cubes == 3 and model.options.epsilon == 0.5
    assert record["rows"] == 400 and record["fingerprint"] == model.fingerprint
    w0, wx, wy, wd = model.weights
    assert wx < 0 and wy < 0  # off-centre cubes fall more often: learned, not given


def test_predict_correct_and_explain_answer_from_the_toy_model(toy):
    d, _ = toy
    model = _model(d)
    plan = {a.split("=")[0]: float(a.split("=")[1]) for a in PLAN}
    r = run("predict", d / "toy.json", *PLAN, "--json")
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["p"] == pytest.approx(float(model.p_values(plan)))
    r = run("correct", d / "toy.json", *PLAN, "--json")
    assert r.exit_code == 0, r.output
    ans = json.loads(r.stdout)
    assert ans["needs_correction"] == (ans["p_current"] <= 0.5)
    if ans["needs_correction"]:
        assert ans["p_solution"] > model.options.target and ans["changed"]
    r = run("explain", d / "toy.json", *PLAN)
    assert r.exit_code == 0 and "P(onTop_3 = 1)" in r.output, r.output
    r = run("correct", d / "toy.json", *PLAN, "--evidence", "onTop_1=1", "--fixed",
            "xOff_1,yOff_1,dropOff_1", "--json")  # fmt: skip
    assert r.exit_code == 0, r.output
    placed = json.loads(r.stdout)
    assert {"xOff_1", "yOff_1", "dropOff_1"}.isdisjoint(placed["changed"])
    rng = np.random.default_rng(3)
    frame = pd.DataFrame({t: rng.uniform(-0.02, 0.02, 30) for t in plan if "Off_" in t})
    frame[[f"dropOff_{k}" for k in (1, 2, 3)]] = 0.02
    frame.to_csv(d / "plans.csv", index=False)
    r = run("correct", d / "toy.json", "--input", d / "plans.csv", "--out", d / "fixed.csv")
    assert r.exit_code == 0, r.output
    fixed = pd.read_csv(d / "fixed.csv")
    assert len(fixed) == 30 and (fixed["p_solution"] >= fixed["p_current"] - 1e-12).all()


def test_show_prints_the_toy_models_weights_and_draws_it(toy):
    d, _ = toy
    r = run("show", d / "toy.json")
    assert r.exit_code == 0 and "weights" in r.output and "|xOff|" in r.output, r.output
    r = run("show", d / "toy.json", "--plot", d / "toy.png", "--json")
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["plot"] == str(d / "toy.png") and (d / "toy.png").stat().st_size


def test_evaluate_scores_the_toy_model_in_the_closed_loop(toy):
    d, _ = toy
    r = run("evaluate", d / "toy.json", d / "test", "--backend", "native", "--out", d / "ev.json")
    assert r.exit_code == 0, r.output
    ev = json.loads((d / "ev.json").read_text())
    assert ev["source"]["kind"] == "toy" and ev["evaluation"]["n"] == 150
    assert ev["evaluation"]["flagged"] > 0 and 0 <= ev["evaluation"]["prevented"] <= 1


def test_choose_picks_the_toy_models_threshold_in_the_closed_loop(toy):
    d, _ = toy
    r = run("choose", d / "train", "--experiment", "e2", "--kind", "toy", "--out",
            d / "chosen.json", "--backend", "native", "--json")  # fmt: skip
    assert r.exit_code == 0, r.output
    record = json.loads(r.stdout.strip().splitlines()[-1])
    chosen = ToyModel.from_json(json.loads((d / "chosen.json").read_text()), "chosen")
    assert chosen.options.epsilon == record["epsilon"] and len(record["scores"]) == 3


def test_options_of_other_kinds_and_adapt_are_refused_in_one_line(toy):
    d, _ = toy
    one_line(run("learn", d / "train", "--kind", "toy", "--iss", "1", "--out", d / "x.json"),
             "--iss: --kind paper only; a toy model does not take it")  # fmt: skip
    one_line(run("adapt", d / "toy.json", d / "test", "--out", d / "a.json"),
             "is a toy model; adapt takes a balance model")  # fmt: skip
    one_line(run("table", "build", d / "toy.json", "--out", d / "t.json"), "needs no lookup table")


def test_an_option_of_one_kind_given_to_another_is_refused_even_at_its_default(tmp_path):
    from tests.search.synth import stack_frame

    stack_frame(500, 1, np.random.default_rng(1)).to_csv(tmp_path / "e1.csv", index=False)
    for option, value in (("--iss", "1"), ("--discretize", "quantile")):
        r = run("learn", tmp_path / "e1.csv", "--experiment", "e1", "--kind", "balance", option,
                value, "--out", tmp_path / "b.json")  # fmt: skip
        one_line(r, f"{option}", "a balance model does not take them")
    r = run("choose", tmp_path / "e1.csv", "--kind", "paper", "--noise-seed", "0", "--out",
            tmp_path / "p.json")  # fmt: skip
    one_line(r, "--noise-seed")


def test_the_toy_is_named_nowhere_outside_its_package():
    for folder in ("search", "stackfix", "benchmarks"):
        for p in (ROOT / folder).rglob("*.py"):
            assert "toykind" not in p.read_text(encoding="utf-8"), p
