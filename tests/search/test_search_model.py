"""Learning a correction model from synthetic stacking data, and the model file."""

from __future__ import annotations

import json

import numpy as np
import pytest

from search.core.errors import InputError, ModelError
from search.paper.config import LearnConfig, default_intervals, parse_intervals
from search.paper.learning import blacklist, learn
from search.paper.model import load_model
from tests.search.synth import stack_frame


@pytest.fixture(scope="module")
def e1_learned():
    frame = stack_frame(20_000, 1, np.random.default_rng(1), n_nan=9)
    return learn(frame, LearnConfig("e1"))


@pytest.fixture(scope="module")
def e2_learned():
    frame = stack_frame(60_000, 3, np.random.default_rng(2), n_nan=4)
    return learn(frame, LearnConfig("e2"))


def test_e1_learns_the_three_causes(e1_learned):
    model, report = e1_learned
    assert report.n_dropped == 9 and report.n_rows == 20_000 - 9
    assert set(report.arcs) == {
        ("xOff_1", "onTop_1"),
        ("yOff_1", "onTop_1"),
        ("dropOff_1", "onTop_1"),
    }
    assert model.space.shape == (5, 5, 3)
    # Centre of the cube, low drop: the synthetic rule says success.
    assert model.p({"xOff_1": 0.0, "yOff_1": 0.0, "dropOff_1": 0.01}) > 0.8
    assert model.p({"xOff_1": 0.028, "yOff_1": 0.0, "dropOff_1": 0.01}) < 0.5


def test_e2_respects_background_knowledge(e2_learned):
    model, report = e2_learned
    treatments = set(model.treatments)
    assert model.space.shape == (5, 5, 3, 5, 5, 3, 3, 3, 3)
    for u, v in report.arcs:
        assert v not in treatments
        assert int(u[-1]) <= int(v[-1]), (u, v)
    assert ("onTop_2", "onTop_3") in report.arcs


def test_blacklist_contents():
    arcs = set(blacklist(["xOff_1", "xOff_2"], ["onTop_1", "onTop_2"]))
    assert ("onTop_1", "xOff_1") in arcs and ("xOff_2", "xOff_1") in arcs
    assert ("onTop_2", "onTop_1") in arcs and ("xOff_2", "onTop_1") in arcs
    assert ("onTop_1", "onTop_2") not in arcs and ("xOff_1", "onTop_2") not in arcs


def test_save_load_and_tamper(e1_learned, tmp_path):
    model, _ = e1_learned
    path = tmp_path / "m.json"
    model.save(path)
    again = load_model(path)
    assert again.fingerprint == model.fingerprint
    assert np.array_equal(again.success_grid(), model.success_grid())
    assert again.meta["n_dropped"] == 9
    d = json.loads(path.read_text())
    d["cpts"]["onTop_1"][0][0][0] = [0.5, 0.5]
    (tmp_path / "bad.json").write_text(json.dumps(d))
    with pytest.raises(ModelError, match="fingerprint"):
        load_model(tmp_path / "bad.json")
    (tmp_path / "cut.json").write_text(path.read_text()[:100])
    with pytest.raises(ModelError, match="JSON"):
        load_model(tmp_path / "cut.json")
    with pytest.raises(ModelError, match="does not exist"):
        load_model(tmp_path / "none.json")


def test_intervals():
    assert default_intervals("e1") == {"xOff_1": 5, "yOff_1": 5, "dropOff_1": 3}
    e2 = default_intervals("e2")
    assert e2["xOff_3"] == 3 and e2["yOff_2"] == 5 and e2["dropOff_1"] == 3
    got = parse_intervals("dropOff_2=4,xOff=4", "e2")
    assert got["xOff_1"] == got["xOff_3"] == 4 and got["dropOff_2"] == 4 and got["dropOff_1"] == 3
    with pytest.raises(InputError, match="unknown variable"):
        parse_intervals("zOff=3", "e1")
    with pytest.raises(InputError, match=r"K in \[2, 1000\]"):
        parse_intervals("xOff=1", "e1")
    with pytest.raises(InputError, match="unknown experiment"):
        default_intervals("e3")


def test_learn_errors():
    frame = stack_frame(500, 1, np.random.default_rng(0))
    with pytest.raises(ModelError, match="lacks column"):
        learn(frame.drop(columns=["yOff_1"]), LearnConfig("e1"))
    with pytest.raises(InputError, match="alpha"):
        learn(frame, LearnConfig("e1", alpha=1.5))
