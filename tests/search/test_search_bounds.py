"""What a user can ask for is bounded, and the held-out choice says what it did: costs with a
limit (candidate breaks, intervals, lanes), ``choose`` on sample labels that are not whole
numbers, on held-out towers without a failure and with a goal no setting reaches, ``eps`` as a
balance target, and a re-simulation store that another run left behind."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from typer.testing import CliRunner

import bn
import search
from search.balance.config import BalanceConfig
from search.balance.selection import BalanceSelection, held_out_model, threshold_choice
from search.cli import app
from search.evaluation.tradeoff import holdout, parse_values
from tests.helpers import one_line
from tests.search.synth import stack_frame, stacks_and_physics

runner = CliRunner()


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def held():
    train, physics = stacks_and_physics(3000)
    grid = BalanceSelection(prevented=1.0, epsilons=(0.01, 0.5), targets=(None, 0.9),
                            tradeoff_n=400)  # fmt: skip
    return held_out_model(train, BalanceConfig("e1"), grid), grid, physics


def test_eps_is_a_balance_target_the_flag_threshold_itself(held):
    h, grid, physics = held
    assert grid.targets == (None, 0.9)
    points = threshold_choice(h.model, h.sample, grid, physics).points
    assert {(p.epsilon, p.target) for p in points} >= {(0.5, 0.5), (0.5, 0.9), (0.01, 0.9)}
    assert parse_values("eps, 0.95", targets=True) == (None, 0.95)


def test_the_rule_says_when_no_setting_reaches_the_goal(held):
    h, grid, physics = held
    choice = threshold_choice(h.model, h.sample, grid, physics)
    best = max(p.prevented for p in choice.points)
    assert best < 1.0  # epsilon 0.01 flags almost nothing: 100% is out of reach
    assert choice.rule.startswith("no setting prevents 100% of the held-out failures")
    assert choice.chosen.prevented == best
    reachable = BalanceSelection(prevented=0.5, epsilons=(0.5,), targets=(0.9,), tradeoff_n=400)
    ok = threshold_choice(h.model, h.sample, reachable, physics)
    assert ok.rule.startswith("the fewest false alarms among the settings that prevent")


def test_held_out_towers_without_a_failure_are_refused_not_scored_nan(held):
    h, grid, physics = held
    stood = h.sample[h.sample["onTop_1"] == 1]
    with pytest.raises(search.InputError, match="none of the .* held-out towers failed"):
        threshold_choice(h.model, stood, grid, physics)


@pytest.mark.parametrize(
    ("sample", "words"),
    [(["a", "b", "c"], "sample in row 1 is 'a'"), ([0.5, 1.5, 2.5], "sample in row 1 is 0.5")],
)
def test_sample_labels_that_are_not_whole_numbers_are_refused_without_warnings(sample, words):
    frame = stack_frame(3, 1, np.random.default_rng(0))
    frame["sample"] = sample
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(search.InputError, match=words):
            holdout(frame)
        with pytest.raises(search.ModelError, match=words):
            search.learn_balance(frame, search.BalanceConfig("e1"))


def test_choose_with_text_samples_is_one_line(tmp_path):
    frame = stack_frame(200, 1, np.random.default_rng(1))
    frame.insert(0, "sample", [f"s{i}" for i in range(len(frame))])
    frame.to_csv(tmp_path / "t.csv", index=False)
    for kind in ("paper", "balance"):
        r = run("choose", tmp_path / "t.csv", "--kind", kind, "--out", tmp_path / "m.json",
                "--backend", "native")  # fmt: skip
        one_line(r, "sample in row 1 is 's0'")
    assert not (tmp_path / "m.json").exists()


def test_candidate_breaks_and_interval_counts_are_bounded(tmp_path):
    frame = stack_frame(300, 1, np.random.default_rng(2))
    frame.to_csv(tmp_path / "t.csv", index=False)
    r = run("learn", tmp_path / "t.csv", "--discretize", "supervised", "--candidates", "100000",
            "--out", tmp_path / "m.json")  # fmt: skip
    one_line(r, "candidates=100000", f"[2, {bn.MAX_CANDIDATES}]")
    r = run("learn", tmp_path / "t.csv", "--intervals", "xOff_1=100000", "--out",
            tmp_path / "m.json")  # fmt: skip
    one_line(r, "xOff_1=100000", "[2, 1000]")
    assert not (tmp_path / "m.json").exists()
    with pytest.raises(bn.DiscretizationError, match="candidates must be an integer in"):
        bn.supervised_breaks(np.linspace(0, 1, 50), np.arange(50) % 2, 3, candidates=10**6)


def test_many_duplicate_levels_are_found_in_linear_time():
    levels = [str(i) for i in range(200_000)] + ["7"]
    with pytest.raises(bn.StructureError, match=r"lists the level\(s\) \['7'\] more than once"):
        bn.DiscreteBN({"a": ()}, {"a": levels}, {"a": np.full(len(levels), 1 / len(levels))})


def test_lanes_are_bounded_in_rollout_and_evaluate(tmp_path):
    from mjxstack.rollout import app as rollout

    r = runner.invoke(rollout, ["--n", "50", "--batch", "1000000", "--out", str(tmp_path / "d")])
    one_line(r, "--batch=1000000", "[1, 65,536]")
    assert not (tmp_path / "d").exists()
    r = run("evaluate", "benchmarks/results/models/e1.json", tmp_path / "nothing",
            "--batch", "1000000")  # fmt: skip
    one_line(r, "--batch", "less than or equal to 65536")


def test_a_store_another_run_left_is_named_with_the_remedy_of_this_command(tmp_path):
    from mjxstack.rollout import app as rollout

    test = tmp_path / "test"
    r = runner.invoke(rollout, ["--n", "120", "--seed", "9", "--backend", "native", "--out",
                                str(test)])  # fmt: skip
    assert r.exit_code == 0, r.output
    model, work = "benchmarks/results/models/e1.json", tmp_path / "work"
    assert run("evaluate", model, test, "--work", work).exit_code == 0
    (store,) = [p for p in work.iterdir() if p.name.startswith("resim-")]
    manifest = json.loads((store / "manifest.json").read_text())
    manifest["identity"]["seed"] = 12345
    (store / "manifest.json").write_text(json.dumps(manifest))
    r = run("evaluate", model, test, "--work", work)
    assert r.exit_code == 2 and "Traceback" not in r.output and "--force" not in r.output
    last = r.stderr.strip().splitlines()[-1]
    assert last.startswith("error: ") and "holds a data set of a different command" in last
    assert last.endswith("it only keeps re-simulations: remove it, or give another --work folder")
