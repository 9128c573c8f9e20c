"""Tower data checked at the edge (search.core.towers): both kinds of learner, ``choose``,
``evaluate``, ``correct --input`` and ``mjxstack.rollout --params`` refuse what no simulator
wrote, with the rows named, and nothing is learned silently."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

import search
from search.cli import app
from tests.helpers import one_line
from tests.search.synth import stack_frame

runner = CliRunner()
KINDS = ("paper", "balance")


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


def refused(r, *words):
    """Exit 2, no traceback, the error on stderr in one line (progress may precede it)."""
    assert r.exit_code == 2 and "Traceback" not in r.output, r.output
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    one_line(type("R", (), {"exit_code": 2, "output": lines[-1]})(), *words)


def _learner(kind):
    if kind == "paper":
        return lambda frame: search.learn(frame, search.LearnConfig("e1"))
    return lambda frame: search.learn_balance(frame, search.BalanceConfig("e1"))


@pytest.fixture(scope="module")
def clean():
    frame = stack_frame(400, 1, np.random.default_rng(2))
    frame.insert(0, "sample", np.arange(len(frame)))
    return frame


@pytest.mark.parametrize("kind", KINDS)
def test_one_absurd_offset_is_refused_with_its_row_not_learned(clean, kind):
    bad = clean.copy()
    bad.loc[17, "xOff_1"] = 1e10
    with pytest.raises(search.ModelError, match=r"xOff_1 = 1e\+10 at sample 17 is outside"):
        _learner(kind)(bad)


@pytest.mark.parametrize("kind", KINDS)
def test_offsets_in_millimetres_are_named_as_a_unit_mistake(clean, kind):
    mm = clean.assign(xOff_1=clean["xOff_1"] * 1000, yOff_1=clean["yOff_1"] * 1000)
    with pytest.raises(search.ModelError, match="look like millimetres: give metres"):
        _learner(kind)(mm)


@pytest.mark.parametrize("kind", KINDS)
def test_a_negative_drop_and_an_infinite_offset_are_refused(clean, kind):
    for col, value in (("dropOff_1", -0.5), ("yOff_1", np.inf)):
        bad = clean.copy()
        bad.loc[3, col] = value
        with pytest.raises(search.ModelError, match=f"{col} = .* at sample 3"):
            _learner(kind)(bad)


def test_the_support_itself_and_a_little_beyond_are_learned(clean):
    edge = clean.copy()
    edge.loc[0, "xOff_1"] = 0.06  # twice the support: a wide experiment, not an error
    search.learn_balance(edge, search.BalanceConfig("e1"))


def test_an_impossible_outcome_sequence_is_refused_by_learn_choose_and_evaluate(tmp_path):
    tower = stack_frame(600, 3, np.random.default_rng(3))
    tower.insert(0, "sample", np.arange(len(tower)))
    fell = np.flatnonzero(tower["onTop_1"].to_numpy() == 0)[:1]
    tower.loc[fell, "onTop_2"] = 1
    tower.to_csv(tmp_path / "t.csv", index=False)
    words = ("onTop_2 = 1 after onTop_1 = 0", f"sample {fell[0]}")
    for kind in KINDS:
        r = run("learn", tmp_path / "t.csv", "--experiment", "e2", "--kind", kind,
                "--out", tmp_path / "m.json")  # fmt: skip
        refused(r, *words)
    refused(run("choose", tmp_path / "t.csv", "--experiment", "e2", "--out", tmp_path / "m.json"),
             *words)  # fmt: skip
    good = stack_frame(3_000, 3, np.random.default_rng(4))
    good.to_csv(tmp_path / "good.csv", index=False)
    assert run("learn", tmp_path / "good.csv", "--experiment", "e2", "--kind", "balance",
               "--out", tmp_path / "m.json").exit_code == 0  # fmt: skip
    refused(run("evaluate", tmp_path / "m.json", tmp_path / "t.csv"), *words)


def test_a_repeated_sample_is_refused_by_learn_correct_and_rollout(clean, tmp_path):
    from mjxstack.rollout import app as rollout

    dup = clean.copy()
    dup.loc[5, "sample"] = 4
    dup.to_csv(tmp_path / "d.csv", index=False)
    refused(run("learn", tmp_path / "d.csv", "--out", tmp_path / "m.json"), "sample 4")
    clean.to_csv(tmp_path / "c.csv", index=False)
    assert run("learn", tmp_path / "c.csv", "--out", tmp_path / "m.json").exit_code == 0
    plans = dup[["sample", "xOff_1", "yOff_1", "dropOff_1"]]
    plans.to_csv(tmp_path / "plans.csv", index=False)
    r = run("correct", tmp_path / "m.json", "--input", tmp_path / "plans.csv",
            "--out", tmp_path / "o.csv")  # fmt: skip
    one_line(r, "sample 4 more than once")
    assert not (tmp_path / "o.csv").exists()
    r = runner.invoke(rollout, ["--params", str(tmp_path / "plans.csv"), "--backend", "native",
                                "--out", str(tmp_path / "data")])  # fmt: skip
    one_line(r, "sample 4 names more than one row")
