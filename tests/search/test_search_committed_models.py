"""The models committed with the results: their tables rebuild from the file alone, and the
binary table equals the JSON table in every state."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import search
from search.paper.table.build import build_table

MODELS = Path(__file__).resolve().parents[2] / "benchmarks" / "results" / "models"
ARRAYS = ("p", "solution", "distance", "reached", "support")


def _model(name: str):
    path = MODELS / name
    if not path.exists():
        pytest.fail(f"committed model {path} is missing (the experiment drivers write it)")
    return search.load_model(path)


@pytest.mark.parametrize("name", ["e1_paper.json", "e2_paper_1stack.json", "e2_paper_3stack.json"])
def test_binary_and_json_tables_agree_in_every_state(name, tmp_path):
    model = _model(name)
    table = build_table(model)  # the model's own options: the table of the results
    assert table.options == model.options
    table.save(tmp_path / "t.json", "json")
    table.save(tmp_path / "t.bin", "binary")
    plain = search.LookupTable.load(tmp_path / "t.json")
    binary = search.LookupTable.load(tmp_path / "t.bin")
    for array in ARRAYS:
        np.testing.assert_array_equal(
            np.asarray(getattr(plain, array)), np.asarray(getattr(binary, array))
        )
        np.testing.assert_array_equal(
            np.asarray(getattr(plain, array)), np.asarray(getattr(table, array))
        )
    rng = np.random.default_rng(0)
    states = rng.choice(table.n_states, size=min(table.n_states, 3000), replace=False)
    space = model.space
    for i in states:
        state = space.unflat(int(i))
        vals = {
            n: space.midpoints[a][k]
            for a, (n, k) in enumerate(zip(space.names, state, strict=True))
        }
        assert plain.lookup(vals) == binary.lookup(vals)


def _balance(name: str):
    path = MODELS / name
    if not path.exists():
        pytest.fail(f"committed model {path} is missing (the experiment drivers write it)")
    return search.load_balance(path)


@pytest.mark.parametrize(
    ("name", "results"), [("e1.json", "e1.json"), ("e2_3stack.json", "e2.json")]
)
def test_our_models_store_the_thresholds_their_results_chose(name, results):
    import json

    record = json.loads((MODELS.parent / results).read_text())
    model = _balance(name)
    chosen = record["ours"]["thresholds"]["chosen"]
    assert (model.options.epsilon, model.options.target) == (chosen["epsilon"], chosen["target"])
    assert model.fingerprint == record["ours"]["model"]["fingerprint"]
    paper = _model("e1_paper.json")
    assert paper.options == search.SearchOptions()  # the paper's single threshold
    assert paper.meta["intervals"] == search.default_intervals("e1")


def test_the_committed_tower_model_explains_the_e2_worked_examples():
    import json

    results = json.loads((MODELS.parent / "e2.json").read_text())
    model = _balance("e2_3stack.json")
    assert results["history_examples"], "e2.json lists no worked examples"
    for example in results["history_examples"]:
        assert model.p(example["values"]) == pytest.approx(example["p_current"], abs=1e-12)
        assert model.p(example["corrected"]) == pytest.approx(example["p_solution"], abs=1e-12)
        assert example["p_current"] <= model.options.epsilon < example["p_solution"]


@pytest.mark.parametrize(("name", "results"), [("e1.json", "noise_e1.json"),
                                               ("e2_3stack.json", "noise_e2.json")])  # fmt: skip
def test_our_models_store_the_thresholds_the_noise_study_chose(name, results):
    import json

    record = json.loads((MODELS.parent / results).read_text())
    model = _balance(name)
    choices = record["choice"]["choices"]
    assert len(model.noise_options) == len(choices) >= 2
    for rec in choices.values():
        noise = search.Noise(**rec["noise"])
        options = model.options_for(noise)
        assert (options.epsilon, options.target) == (rec["chosen"]["epsilon"],
                                                     rec["chosen"]["target"])  # fmt: skip
    assert model.options_for(None) == model.options  # noise-free answers keep their options
