"""Adaptation: a balance model as the prior of a model for towers of another height or cube
(``search.balance.adapt``, ``bn.fit_logistic_and(prior=)``, ``stackfix adapt``), and learning a
balance model of any height (``BalanceConfig("e2", cubes=N)``, ``stackfix learn --cubes``)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

import bn
import search
from search.balance.adapt import adapt_balance, choose_prior_sd
from search.balance.synthetic import THRESHOLD, towers
from search.cli import app
from tests.helpers import one_line

runner = CliRunner()


def run(*args):
    return runner.invoke(app, [str(a) for a in args])


@pytest.fixture(scope="module")
def three():
    return search.learn_balance(towers(20_000, 3, seed=1), search.BalanceConfig("e2"))[0]


def _tip(cause) -> float:
    """Where a one-parent overhang cause tips (m)."""
    return -cause.weights[0] / cause.weights[1]


def _tip_at_lowest_drop(cause) -> float:
    """Where an overhang cause (its first parent), with a drop or a landing as the other
    parents, tips at the lowest drop (5 mm) and a centred landing."""
    rest = sum(w * (0.005 if p.startswith("dropOff") else 0.0)
               for p, w in zip(cause.parents[1:], cause.weights[2:], strict=True))  # fmt: skip
    return -(cause.weights[0] + rest) / cause.weights[1]


def test_a_prior_keeps_few_rows_from_moving_a_threshold_they_cannot_place():
    rng = np.random.default_rng(0)
    a = rng.uniform(0, 0.03, 200_000)
    child = (a < 0.024).astype(int)
    truth = bn.fit_logistic_and({"c": {"|a|": a}}, child).causes
    errors = {"alone": [], "held": []}
    for seed in range(20):
        idx = np.random.default_rng(seed).choice(len(a), 30, replace=False)
        few = {"c": {"|a|": a[idx]}}
        alone = bn.fit_logistic_and(few, child[idx]).causes[0]
        held = bn.fit_logistic_and(few, child[idx], prior=truth, prior_sd=0.3).causes[0]
        errors["alone"].append(abs(_tip(alone) - 0.024))
        errors["held"].append(abs(_tip(held) - 0.024))
    assert np.mean(errors["held"]) < 0.5 * np.mean(errors["alone"])


def test_a_prior_with_other_parents_is_refused_by_name():
    cause = bn.LogisticCause("c", ("|b|",), (1.0, -2.0))
    with pytest.raises(bn.DataError, match=r"cause 'c' needs parents \['\|a\|'\], the prior has"):
        bn.fit_logistic_and({"c": {"|a|": np.linspace(0, 1, 50)}}, np.arange(50) % 2,
                            prior=[cause])  # fmt: skip


def test_a_balance_model_of_any_height_is_learned_from_its_towers():
    four, report = search.learn_balance(
        towers(8000, 4, seed=3), search.BalanceConfig("e2", cubes=4)
    )
    assert four.n_cubes == 4 and four.goal.variable == "onTop_4"
    assert set(report.parents) == {f"onTop_{k}" for k in range(1, 5)}
    assert four.meta["config"]["cubes"] == 4
    assert "cubes" not in search.BalanceConfig("e2").to_json()  # the old record's form
    with pytest.raises(search.InputError, match="cubes=11"):
        search.BalanceConfig("e2", cubes=11)


def test_adapting_moves_the_weights_as_far_as_the_prior_lets_them(three):
    new = towers(3000, 4, seed=4)
    tight, done = adapt_balance(three, new, prior_sd=1e-4)
    loose, _ = adapt_balance(three, new, prior_sd=100.0)
    transferred = three.for_height(4)
    assert done.n_cubes == 4 and done.from_cubes == 3 and done.n_rows == 3000
    for k in range(4):
        for t, c, free in zip(transferred.stages[k], tight.stages[k], loose.stages[k], strict=True):
            assert c.parents == t.parents == free.parents
            np.testing.assert_allclose(c.weights, t.weights, rtol=1e-2, atol=1e-2)
    # with a loose prior the new towers decide: the edge's sharpness moves, the tip stays
    # where the towers tip
    free = next(c for c in loose.stages[3] if c.name == "xBal_4_2")
    held = next(c for c in transferred.stages[3] if c.name == "xBal_4_2")
    assert free.parents[0] == "|xOver_4_2|"
    assert abs(free.weights[1] / held.weights[1] - 1) > 0.1
    assert _tip_at_lowest_drop(free) == pytest.approx(THRESHOLD, abs=0.002)
    assert tight.meta["adapted"]["from_fingerprint"] == three.fingerprint


def test_the_prior_strength_is_chosen_on_held_out_new_towers(three):
    adapted, done = choose_prior_sd(three, towers(1500, 4, seed=5), grid=(0.1, 10.0))
    losses = done.held_out["log_loss"]
    best = min(losses, key=losses.get)
    assert done.prior_sd == (0.0 if best == "none" else float(best))
    assert done.held_out["held_out"] == 300 and done.held_out["fit"] == 1200
    assert adapted.meta["adapted"]["choice"]["log_loss"] == losses
    with pytest.raises(search.ModelError, match="too few"):
        choose_prior_sd(three, towers(4, 4, seed=6))


def test_adapt_a_smaller_cube_records_the_scene(three):
    small = search.Scene(cube_size=0.04)
    adapted, _ = adapt_balance(three, towers(2000, 3, seed=7), scene=small, prior_sd=1.0)
    assert adapted.scene == small and adapted.n_cubes == 3


def test_stackfix_adapt_writes_a_model_every_command_answers(three, tmp_path):
    three.save(tmp_path / "three.json")
    towers(1500, 4, seed=8).to_csv(tmp_path / "new.csv", index=False)
    r = run("adapt", tmp_path / "three.json", tmp_path / "new.csv", "--out", tmp_path / "four.json",
            "--json")  # fmt: skip
    assert r.exit_code == 0, r.output
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    assert summary["from_cubes"] == 3 and summary["cubes"] == 4 and summary["rows"] == 1500
    four = search.load_balance(tmp_path / "four.json")
    assert four.n_cubes == 4 and four.fingerprint == summary["fingerprint"]
    action = [f"{k}_{i}={v}" for i in range(1, 5) for k, v in (("xOff", 0.0), ("yOff", 0.0),
                                                                ("dropOff", 0.01))]  # fmt: skip
    r = run("predict", tmp_path / "four.json", *action, "--json")
    assert r.exit_code == 0 and json.loads(r.stdout)["p"] > 0.9, r.output
    r = run("adapt", tmp_path / "three.json", tmp_path / "new.csv", "--out",
            tmp_path / "given.json", "--prior-sd", "2")  # fmt: skip
    assert r.exit_code == 0 and "prior sd 2, as given" in r.stdout, r.output


def test_stackfix_adapt_refuses_in_one_line(three, tmp_path):
    three.save(tmp_path / "three.json")
    towers(500, 4, seed=9).to_csv(tmp_path / "new.csv", index=False)
    paper = "benchmarks/results/models/e1_paper.json"
    one_line(run("adapt", paper, tmp_path / "new.csv", "--out", tmp_path / "o.json"),
             "is a paper model; adapt takes a balance model")  # fmt: skip
    r = run("adapt", tmp_path / "three.json", tmp_path / "new.csv", "--out", tmp_path / "o.json",
            "--prior-sd", "-1")  # fmt: skip
    one_line(r, "'--prior-sd'", "positive number, got -1.0")
    one_line(run("adapt", tmp_path / "three.json", tmp_path / "new.csv", "--out",
                 tmp_path / "three.json"), "is the input")  # fmt: skip
    new = towers(500, 4, seed=9)
    for name, frame, words in (
        ("no-outcome", new.drop(columns=["onTop_4"]), "missing ['onTop_4']"),
        ("mm", new.assign(xOff_1=new["xOff_1"] * 1000), "look like millimetres"),
        ("few", new.head(3), "too few to hold out"),
        ("impossible", new.assign(onTop_4=1), "onTop_4 = 1 after onTop_3 = 0"),
    ):
        frame.to_csv(tmp_path / f"{name}.csv", index=False)
        one_line(run("adapt", tmp_path / "three.json", tmp_path / f"{name}.csv", "--out",
                     tmp_path / "o.json"), words)  # fmt: skip
    assert not (tmp_path / "o.json").exists()
    assert search.load_balance(tmp_path / "three.json").fingerprint == three.fingerprint


def test_learn_cubes_for_the_balance_kind_and_refused_for_the_paper(tmp_path):
    towers(4000, 4, seed=10).to_csv(tmp_path / "four.csv", index=False)
    r = run("learn", tmp_path / "four.csv", "--kind", "balance", "--experiment", "e2",
            "--cubes", "4", "--out", tmp_path / "m.json")  # fmt: skip
    assert r.exit_code == 0 and "(4 cubes)" in r.stdout, r.output
    assert search.load_balance(tmp_path / "m.json").n_cubes == 4
    r = run("learn", tmp_path / "four.csv", "--experiment", "e2", "--cubes", "4",
            "--out", tmp_path / "p.json")  # fmt: skip
    one_line(r, "--cubes: the paper's network is learned for its experiment's height")
    assert not (tmp_path / "p.json").exists()


def rollout(out, *args):
    """A native data set at ``out`` from ``python -m mjxstack.rollout``'s options ``args``."""
    from mjxstack.rollout import app

    r = runner.invoke(app, [*map(str, args), "--backend", "native", "--out", str(out)])
    assert r.exit_code == 0, r.output
    return out


def adapt_thresholds(model, data, out) -> dict:
    """``stackfix adapt --thresholds`` on native simulations: its summary record."""
    r = run("adapt", model, data, "--out", out, "--thresholds", "--backend", "native", "--json")
    assert r.exit_code == 0, r.output
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_adapt_thresholds_chooses_them_again_in_the_closed_loop_on_held_out_towers(tmp_path):
    new = rollout(tmp_path / "new", "--experiment", "e1", "--n", 600, "--seed", 41,
                  "--cube-size", 0.045)  # fmt: skip
    model = "benchmarks/results/models/e1.json"
    summary = adapt_thresholds(model, new, tmp_path / "a.json")
    chosen = summary["thresholds"]["chosen"]
    assert summary["thresholds"]["held_out_towers"] == 120
    assert summary["scene"]["cube_size"] == 0.045
    adapted = search.load_balance(tmp_path / "a.json")
    assert (adapted.options.epsilon, adapted.options.target) == (
        chosen["epsilon"],
        chosen["target"],
    )
    assert adapted.scene.cube_size == 0.045
    r = run("adapt", model, new, "--out", tmp_path / "b.json", "--thresholds", "--prior-sd", "1")
    one_line(r, "--thresholds chooses the prior's strength")


def test_choose_cubes_chooses_a_balance_model_of_that_height(tmp_path):
    towers(2000, 4, seed=11).to_csv(tmp_path / "four.csv", index=False)
    r = run("choose", tmp_path / "four.csv", "--kind", "balance", "--experiment", "e2",
            "--cubes", "4", "--tradeoff-n", "400", "--min-each", "20", "--epsilons", "0.5,0.9",
            "--targets", "0.99",
            "--backend", "native", "--out", tmp_path / "m.json")  # fmt: skip
    assert r.exit_code == 0, r.output
    chosen = search.load_balance(tmp_path / "m.json")
    assert chosen.n_cubes == 4 and chosen.meta["config"]["cubes"] == 4
    assert chosen.options.epsilon in (0.5, 0.9) and chosen.options.target == 0.99
    r = run("choose", tmp_path / "four.csv", "--experiment", "e2", "--cubes", "4",
            "--out", tmp_path / "p.json")  # fmt: skip
    one_line(r, "--cubes: the paper's network is learned for its experiment's height")
    assert not (tmp_path / "p.json").exists()


def test_adapting_a_single_stack_model_to_towers_chooses_by_the_towers_rule(tmp_path):
    two = rollout(tmp_path / "two", "--experiment", "e2", "--cubes", 2, "--n", 500, "--seed", 43)
    summary = adapt_thresholds("benchmarks/results/models/e1.json", two, tmp_path / "a.json")
    rule = summary["thresholds"]["rule"]
    assert "99.5% of the held-out failures" in rule  # a tower's goal, not a single stack's 99.9%


def test_adapt_thresholds_refuses_a_choice_from_a_handful_of_towers_and_keeps_none(tmp_path):
    """The round-4 finding: 50 new towers held out 10, nearly all fallen, and the choice
    lowered the flag threshold to 0.3; now the counts are named and nothing is written."""
    few = rollout(tmp_path / "few", "--experiment", "e2", "--n", 50, "--seed", 44)
    r = run("adapt", "benchmarks/results/models/e2_3stack.json", few, "--out", tmp_path / "a.json",
            "--thresholds", "--backend", "native")  # fmt: skip
    line = one_line(r, "held-out towers", "that failed and", "that stood: it needs at least 30")
    assert "without --thresholds, adapt keeps the model's own thresholds" in line
    assert not (tmp_path / "a.json").exists()
    forced = run("adapt", "benchmarks/results/models/e2_3stack.json", few, "--out",
                 tmp_path / "f.json", "--thresholds", "--min-each", "0",
                 "--backend", "native")  # fmt: skip
    assert forced.exit_code == 0, forced.output
    one_line(run("adapt", "benchmarks/results/models/e2_3stack.json", few, "--out",
                 tmp_path / "g.json", "--min-each", "0"), "give --thresholds too")  # fmt: skip


def test_adapt_thresholds_drops_the_noise_levels_chosen_on_the_source_towers(tmp_path):
    new = rollout(tmp_path / "new", "--experiment", "e2", "--n", 800, "--seed", 45)
    source = search.load_balance("benchmarks/results/models/e2_3stack.json")
    assert source.noise_options  # the committed model stores noise levels
    r = run("adapt", "benchmarks/results/models/e2_3stack.json", new, "--out", tmp_path / "a.json",
            "--thresholds", "--backend", "native")  # fmt: skip
    assert r.exit_code == 0, r.output
    assert "were chosen on the source model's towers: dropped" in r.output
    assert "that failed and" in r.output and "that stood" in r.output  # the counts it rests on
    adapted = search.load_balance(tmp_path / "a.json")
    assert adapted.noise_options == ()
    dropped = adapted.meta["adapted"]["noise_levels_dropped"]
    assert dropped == [o.noise.label() for o in source.noise_options]
