"""Learning options beyond the paper: stage-aware tests, supervised intervals, balance causes."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import bn
from search.core.errors import InputError
from search.core.knowledge import StageAwareTest
from search.paper.config import LearnConfig
from search.paper.learning import learn
from search.paper.model import load_model
from tests.search.helpers import towers


@pytest.fixture(scope="module")
def train():
    return towers(60_000, 3, seed=21)


@pytest.fixture(scope="module")
def held():
    return towers(20_000, 3, seed=22)


def _coded(frame):
    cols = {c: frame[c].to_numpy() for c in frame.columns if c.startswith("onTop_")}
    cols["xOff_1"] = (frame["xOff_1"].to_numpy() > 0).astype(int)
    levels = dict.fromkeys(cols, ("0", "1"))
    return bn.DiscreteData.from_columns(cols, levels)


def test_stage_aware_test_uses_the_towers_that_reached_the_stage(train):
    data = _coded(train)
    test = StageAwareTest(data)
    reached = train["onTop_2"].to_numpy() == 1
    sub = bn.DiscreteData.from_columns(
        {n: data.column(n)[reached] for n in data.names}, data.all_levels
    )
    want = bn.ci_test(sub, "xOff_1", "onTop_3").p_value
    assert test("xOff_1", "onTop_3", ()) == pytest.approx(want, rel=1e-12)
    # earlier outcomes leave the conditioning set (they are 1 on those rows) ...
    assert test("xOff_1", "onTop_3", ("onTop_1",)) == pytest.approx(want, rel=1e-12)
    # ... and an earlier outcome is independent of onTop_3 among those towers
    assert test("onTop_1", "onTop_3", ()) == 1.0
    # tests without a later stage use every row
    assert test("xOff_1", "onTop_1", ()) == pytest.approx(
        bn.ci_test(data, "xOff_1", "onTop_1").p_value, rel=1e-12
    )


def _log_loss(model, frame):
    state_p = []
    space = model.space
    grid = model.success_grid()
    for _, row in frame.iterrows():
        state_p.append(grid[space.state_of({t: row[t] for t in space.names})])
    p = np.clip(np.asarray(state_p), 1e-6, 1 - 1e-6)
    y = frame["onTop_3"].to_numpy() == 1
    return float(-np.mean(np.where(y, np.log(p), np.log1p(-p))))


def test_balance_learns_latent_causes_that_predict_better(train, held, tmp_path):
    intervals = {
        f"{k}_{i}": (3 if k == "dropOff" else 8)
        for i in (1, 2, 3)
        for k in ("xOff", "yOff", "dropOff")
    }
    cfg = LearnConfig("e2", intervals, discretization="interval", stage_aware=True)
    plain, _ = learn(train, cfg)
    bal, _ = learn(train, cfg.replace(balance=True))
    net = bal.network
    assert set(bal.latent) >= {"xOk_3", "yOk_3"} and "xOk_3" in net.parents("onTop_3")
    assert set(net.parents("xOk_3")) <= {"xOff_1", "xOff_2", "xOff_3"}
    assert all(bal.meta["em"][o]["converged"] for o in bal.meta["em"])
    cpt = net.cpt("onTop_3")  # the deterministic AND of onTop_2 and the causes
    assert set(np.unique(cpt)) == {0.0, 1.0}
    with pytest.raises(InputError, match="latent cause"):
        bal.success_grid({"xOk_3": "1"})
    assert _log_loss(bal, held.head(4000)) < _log_loss(plain, held.head(4000))
    bal.save(tmp_path / "b.json")
    back = load_model(tmp_path / "b.json")
    assert back.fingerprint == bal.fingerprint and back.latent == bal.latent
    np.testing.assert_array_equal(back.success_grid(), bal.success_grid())


def test_supervised_intervals_put_breaks_at_the_face_edge():
    rng = np.random.default_rng(5)
    x = rng.uniform(-0.03, 0.03, 30_000)
    frame = pd.DataFrame(
        {
            "xOff_1": x,
            "yOff_1": rng.uniform(-0.01, 0.01, 30_000),
            "dropOff_1": rng.uniform(0.005, 0.05, 30_000),
            "onTop_1": (np.abs(x) < 0.025).astype(int),
        }
    )
    cfg = LearnConfig(
        "e1",
        {"xOff_1": 3, "yOff_1": 2, "dropOff_1": 2},
        discretization="supervised",
        candidates=300,
    )
    model, _ = learn(frame, cfg)
    inner = model.discretizer.edges("xOff_1")[1:-1]
    np.testing.assert_allclose(inner, [-0.025, 0.025], atol=3e-4)
    assert model.meta["discretization"] == "supervised"
