"""The balance model under execution noise: P over the executed action, corrections that hold
under it, placed cubes without error, the paired draws of the closed loop, and the words.

The model is written by hand with the committed E2 model's shape (a steep first level, softer
levels above, landings and drops), so Monte Carlo over the executed action is the reference.
"""

import json

import numpy as np
import pandas as pd
import pytest
from scipy.special import log_expit, log_ndtr

from bn.logistic import LogisticCause
from search.balance.model import BalanceModel
from search.balance.noise_kernels import MIXTURE
from search.core.errors import InputError, ModelError
from search.core.noise import DROP_FLOOR, Noise, parse_noise
from search.core.options import SearchOptions
from search.core.query import Query, correct, predict
from search.evaluation.closed_loop import evaluate
from search.evaluation.execution import errors, execute

CAUSES = [
    [
        LogisticCause("xBal_1_1", ("|xOver_1_1|", "dropOff_1"), (640.0, -25900.0, -66.0)),
        LogisticCause("yBal_1_1", ("|yOver_1_1|", "dropOff_1"), (640.0, -25900.0, -66.0)),
    ],
    [
        LogisticCause(
            "xBal_2_1", ("|xOver_2_1|", "xLand_2_1", "dropOff_2"), (48.9, -1480.0, -470.0, -45.0)
        ),
        LogisticCause(
            "yBal_2_1", ("|yOver_2_1|", "yLand_2_1", "dropOff_2"), (48.9, -1480.0, -470.0, -45.0)
        ),
        LogisticCause("xBal_2_2", ("|xOver_2_2|", "dropOff_2"), (138.0, -5660.0, -65.0)),
        LogisticCause("yBal_2_2", ("|yOver_2_2|", "dropOff_2"), (138.0, -5660.0, -65.0)),
    ],
]
NOISE = Noise(xy=0.002, drop=0.001)


@pytest.fixture(scope="module")
def model():
    return BalanceModel(2, CAUSES, options=SearchOptions(epsilon=0.9, target=0.99))


def plan_of(x1=0.0, x2=0.0, y1=0.0, y2=0.0, d1=0.01, d2=0.01):
    return {
        "xOff_1": x1, "yOff_1": y1, "dropOff_1": d1, "xOff_2": x2, "yOff_2": y2, "dropOff_2": d2,
    }  # fmt: skip


def monte_carlo(model, plan, noise, n=400_000, fixed=(), seed=0):
    """P(goal) averaged over executed actions drawn as the hand draws them (drop floor)."""
    rng = np.random.default_rng(seed)
    vals = {}
    for t in model.treatments:
        v = np.full(n, plan[t])
        if t not in fixed:
            v = v + noise.sd_of(t) * rng.standard_normal(n)
            if t.startswith("dropOff"):
                v = np.maximum(v, DROP_FLOOR)
        vals[t] = v
    return float(model.p_values(vals).mean())


def test_the_mixture_is_the_logistic_to_a_tenth_of_a_percent_of_its_tails():
    t = np.linspace(0.0, 30.0, 301)
    tail = np.logaddexp.reduce(
        np.log(MIXTURE[1])[:, None] + log_ndtr(-t[None, :] / MIXTURE[0][:, None]), axis=0
    )
    assert np.max(np.abs(tail - log_expit(-t))) < 1e-3
    assert MIXTURE[1].sum() == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize(
    ("plan", "noise"),
    [
        (plan_of(x1=0.02), NOISE),
        (plan_of(x1=0.018, x2=0.01), NOISE),
        (plan_of(x1=0.012, x2=0.018, y1=-0.01), NOISE),
        (plan_of(x1=-0.015, x2=-0.012, d2=0.005), NOISE),
        (plan_of(x1=0.02, y1=0.021), Noise(xy=0.001)),
        (plan_of(x1=0.01, x2=0.02), Noise(xy=0.003, drop=0.002)),
    ],
)
def test_p_under_noise_is_the_expectation_over_the_executed_action(model, plan, noise):
    got = model.p(plan, noise=noise)
    want = monte_carlo(model, plan, noise)
    assert got == pytest.approx(want, abs=0.01)
    if want < 0.999:  # the failures, to within a fifth
        assert (1 - got) / (1 - want) == pytest.approx(1.0, abs=0.2)
    assert got < model.p(plan)  # an error can only move a centred plan towards an edge


def test_without_noise_every_answer_is_the_exact_one_bit_for_bit(model):
    rng = np.random.default_rng(3)
    vals = {t: rng.uniform(-0.025, 0.025, 200) for t in model.treatments if "Off" in t}
    vals |= {"dropOff_1": np.full(200, 0.01), "dropOff_2": rng.uniform(0.005, 0.05, 200)}
    vals = {t: vals[t] for t in model.treatments}
    plain = model.answers(vals)
    zero = model.answers(vals, options=model.options.replace(noise=Noise()))
    for a, b in ((plain.p, zero.p), (plain.p_solution, zero.p_solution)):
        assert np.array_equal(a, b)
    for t in model.treatments:
        assert np.array_equal(plain.corrected[t], zero.corrected[t])
    one = plan_of(x1=0.024)
    assert model.p(one) == model.p(one, noise="none")
    assert model.correct_one(one).corrected == model.correct_one(one, noise=Noise()).corrected


def test_a_correction_reaches_its_target_under_the_noise(model):
    plan = plan_of(x1=0.02, x2=0.012)
    exact = model.correct_one(plan)
    noisy = model.correct_one(plan, noise=NOISE, target=0.999)
    assert noisy.needs_correction and noisy.reached and noisy.p_solution > 0.999
    assert monte_carlo(model, noisy.corrected, NOISE) > 0.998
    assert monte_carlo(model, exact.corrected, NOISE) < 0.99  # the exact answer does not hold
    assert noisy.moved_m > exact.moved_m


def test_placed_cubes_have_no_error_left(model):
    plan = plan_of(x1=0.02, x2=0.0)
    placed = ("xOff_1", "yOff_1", "dropOff_1")
    got = model.p(plan, noise=NOISE, fixed=placed)
    assert got == pytest.approx(monte_carlo(model, plan, NOISE, fixed=placed), abs=0.005)
    assert got > model.p(plan, noise=NOISE)
    a = model.correct_one(plan, noise=NOISE, fixed=placed, evidence={"onTop_1": "1"})
    assert all(a.corrected[t] == plan[t] for t in placed)


def test_the_explanation_says_when_a_plan_is_flagged_only_because_of_the_noise(model):
    plan = plan_of(x1=0.022)  # P 0.996 as planned, 0.83 under the noise
    assert not model.options.flags(model.p(plan))
    a = model.correct_one(plan, noise=NOISE)
    text = " ".join(a.explanation)
    assert a.needs_correction
    assert text.startswith("Stands as planned")
    assert "+x edge" in text and "xy=2mm,drop=1mm" in text and "move cube 1" in text
    assert a.weakest["direction"] == "+" and a.weakest["axis"] == "x"
    assert a.to_json()["noise"] == {"xy": 0.002, "drop": 0.001}


def test_thresholds_chosen_for_a_noise_come_with_it(model, tmp_path):
    chosen = model.with_noise_options(SearchOptions(epsilon=0.95, target=0.999, noise=NOISE))
    assert chosen.options_for(NOISE).epsilon == 0.95
    assert chosen.options_for(Noise(xy=0.0019, drop=0.001)).target == 0.999  # the nearest
    assert chosen.options_for(Noise(xy=0.0002)).epsilon == 0.9  # nearer the noise-free level
    assert chosen.options_for(None) is chosen.options
    chosen.save(tmp_path / "m.json")
    from search.balance.io import load_balance

    back = load_balance(tmp_path / "m.json")
    assert back.noise_options == chosen.noise_options
    q = Query(noise="xy=2mm,drop=1mm")
    assert correct(back, plan_of(x1=0.02), q).epsilon == 0.95
    assert correct(back, plan_of(x1=0.02), Query(noise=NOISE, epsilon=0.5)).epsilon == 0.5
    pred = predict(back, plan_of(x1=0.02), q).to_json()
    assert pred["p"] < pred["p_without_noise"] and pred["noise"] == NOISE.to_json()


def test_noise_is_refused_where_it_cannot_be_answered(model):
    with pytest.raises(InputError, match="is not in"):
        parse_noise("xy=30mm")
    with pytest.raises(InputError, match="did you mean xy=2mm"):
        parse_noise("xy=2")
    with pytest.raises(InputError, match="gives xy twice"):
        parse_noise("xy=1mm,xy=2mm")
    with pytest.raises(InputError, match="expected 'xy=2mm,drop=1mm'"):
        parse_noise("sigma=2mm")
    upward = [[LogisticCause("xBal_1_1", ("|xOver_1_1|",), (10.0, 500.0))]]
    odd = BalanceModel(1, upward)
    assert odd.p({"xOff_1": 0.0, "yOff_1": 0.0, "dropOff_1": 0.01}) > 0.99  # exact: answered
    with pytest.raises(ModelError, match="weaken with the overhang"):
        odd.p({"xOff_1": 0.0, "yOff_1": 0.0, "dropOff_1": 0.01}, noise=NOISE)


def test_the_paper_family_refuses_noise_in_one_line():
    from search.core.sources import load_source

    paper = load_source("benchmarks/results/models/e1_paper.json")
    action = {"xOff_1": 0.02, "yOff_1": 0.0, "dropOff_1": 0.01}
    with pytest.raises(InputError, match="answers for the exact action"):
        correct(paper, action, Query(noise="xy=2mm"))
    correct(paper, action, Query(noise="none"))  # no noise: answered


def test_the_hands_draws_are_paired_and_depend_only_on_the_tower():
    samples = np.array([4, 9, 2, 7])
    e = errors(["xOff_1", "dropOff_2"], samples, NOISE, seed=5)
    again = errors(["dropOff_2", "xOff_1"], samples[::-1], NOISE, seed=5)
    assert np.array_equal(e["xOff_1"], again["xOff_1"][::-1])
    assert not np.array_equal(e["xOff_1"], errors(["xOff_1"], samples, NOISE, seed=6)["xOff_1"])
    assert not np.allclose(e["xOff_1"] / 0.002, e["dropOff_2"] / 0.001)  # own streams
    big = errors(["xOff_1"], np.arange(40_000), NOISE, seed=1)["xOff_1"]
    assert big.std() == pytest.approx(0.002, rel=0.02) and abs(big.mean()) < 3e-5
    plan = {"xOff_1": np.zeros(4), "dropOff_2": np.full(4, DROP_FLOOR)}
    out = execute(plan, samples, NOISE, seed=5)
    assert np.array_equal(out["xOff_1"], e["xOff_1"])
    assert (out["dropOff_2"] >= DROP_FLOOR).all() and (out["dropOff_2"] > DROP_FLOOR).any()
    with pytest.raises(InputError, match="sample indices"):
        errors(["xOff_1"], np.array([0.5]), NOISE, seed=1)


def _physics(model):
    """A simulator of the model's own physics made deterministic: a tower stands when P > 0.5
    for its executed action; it records every plan it was given."""
    seen = []

    def simulate(plans: pd.DataFrame) -> pd.DataFrame:
        seen.append(plans.copy())
        vals = {t: plans[t].to_numpy() for t in model.treatments}
        out = {"sample": plans["sample"].to_numpy()}
        for k in (1, 2):
            stage = BalanceModel(k, CAUSES[:k]).p_values(
                {t: vals[t] for t in vals if int(t[-1]) <= k}
            )
            out[f"onTop_{k}"] = (stage > 0.5).astype(int)
        out["onTop_2"] = out["onTop_2"] * out["onTop_1"]
        return pd.DataFrame(out)

    return simulate, seen


def test_the_closed_loop_executes_every_plan_with_the_same_error(model):
    rng = np.random.default_rng(8)
    n = 400
    test = pd.DataFrame(
        {t: np.clip(rng.normal(0, 0.012, n), -0.03, 0.03) for t in model.treatments}
    )
    test["dropOff_1"], test["dropOff_2"] = 0.01, 0.01
    test["onTop_1"], test["onTop_2"], test["sample"] = 1, 1, np.arange(n)
    simulate, seen = _physics(model)
    blind = evaluate(model, test, simulate, execution=NOISE, noise_seed=3)
    base_calls = seen[0]
    assert len(base_calls) == n  # the baseline: every uncorrected plan, executed
    hand = execute(
        {t: test[t].to_numpy() for t in model.treatments}, test["sample"].to_numpy(), NOISE, 3
    )
    assert np.allclose(base_calls["xOff_1"].to_numpy(), hand["xOff_1"])
    aware = evaluate(model, test, simulate, noise=NOISE, execution=NOISE, noise_seed=3)
    online = evaluate(
        model, test, simulate, noise=NOISE, execution=NOISE, noise_seed=3, mode="online"
    )
    assert blind.baseline_failures == aware.baseline_failures == online.baseline_failures > 0
    assert aware.failures < blind.failures
    assert online.failures <= aware.failures
    rec = aware.to_json()
    assert rec["conditions"]["execution_noise"] == NOISE.to_json()
    assert sum(rec["failures_by_cause"].values()) == aware.failures
    assert "executed_xOff_1" in aware.towers.columns
    quiet = evaluate(model, test, simulate)  # no noise: the record keeps its form
    assert "conditions" not in quiet.to_json()


def test_online_reads_a_cube_that_landed_past_the_range_at_its_end(model):
    # a drop planned at the top of its range lands above it under the hand's error: the
    # online loop queries the placed cube at the range's end instead of refusing the tower
    rng = np.random.default_rng(9)
    n = 200
    test = pd.DataFrame(
        {t: np.clip(rng.normal(0, 0.012, n), -0.03, 0.03) for t in model.treatments}
    )
    test["dropOff_1"], test["dropOff_2"] = model.ranges["dropOff_1"][1], 0.01
    test["onTop_1"], test["onTop_2"], test["sample"] = 1, 1, np.arange(n)
    hand = execute({"dropOff_1": test["dropOff_1"].to_numpy()}, test["sample"].to_numpy(),
                   NOISE, 4)  # fmt: skip
    assert (hand["dropOff_1"] > model.ranges["dropOff_1"][1]).any()
    simulate, _ = _physics(model)
    online = evaluate(
        model, test, simulate, noise=NOISE, execution=NOISE, noise_seed=4, mode="online"
    )
    assert online.n == n


def test_evaluate_takes_the_robots_camera_online_and_refuses_it_alone(tmp_path):
    from typer.testing import CliRunner

    from mjxstack.rollout import app as rollout
    from search.cli import app

    runner = CliRunner()
    r = runner.invoke(rollout, ["--experiment", "e2", "--n", "60", "--seed", "31", "--backend",
                                "native", "--out", str(tmp_path / "test")])  # fmt: skip
    assert r.exit_code == 0, r.output
    base = ["evaluate", "benchmarks/results/models/e2_3stack.json", str(tmp_path / "test"),
            "--backend", "native", "--execution-noise", "xy=2mm,drop=1mm"]  # fmt: skip
    r = runner.invoke(app, [*base, "--online", "--observation-noise", "xy=1mm", "--json"])
    assert r.exit_code == 0, r.output
    record = json.loads(r.stdout.strip().splitlines()[-1])
    assert record["evaluation"]["conditions"]["observation_noise"] == {"xy": 0.001, "drop": 0.0}
    r = runner.invoke(app, [*base, "--observation-noise", "xy=1mm"])
    assert r.exit_code == 2 and "give mode='online' (--online)" in r.output, r.output
