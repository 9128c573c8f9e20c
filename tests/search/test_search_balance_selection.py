"""The balance model's held-out choice, step by step: the rule that picks a setting
(:func:`search.balance.selection.least_alarms`), the closed loop it reads
(:func:`threshold_choice`), the held-out split, and the final model that stores the choice
(:func:`search.select_balance`); all on synthetic drops whose physics is a known rule."""

from __future__ import annotations

import math

import pytest

import search
from search.balance.selection import (
    BalanceSelection,
    choose_balance_thresholds,
    held_out_model,
    least_alarms,
    threshold_choice,
)
from search.evaluation.synthetic import stacks_and_physics
from search.evaluation.tradeoff import Point


def point(epsilon, target, prevented, alarms, new=0, baseline=100):
    failures = round(baseline * (1 - prevented)) if not math.isnan(prevented) else 0
    return Point(epsilon, target, 0, prevented, alarms, 0.0, new, failures, baseline, 10, 1000)


# ----------------------------------------------------------------------- the rule


def test_the_fewest_alarms_among_the_settings_that_reach_the_goal():
    pts = [point(0.5, 0.9, 0.990, 0.02), point(0.8, 0.9, 0.996, 0.09),
           point(0.9, 0.9, 0.999, 0.20), point(0.7, 0.95, 0.995, 0.07)]  # fmt: skip
    assert (least_alarms(pts, 0.995).epsilon, least_alarms(pts, 0.995).target) == (0.7, 0.95)
    assert least_alarms(pts, 0.999).epsilon == 0.9
    assert least_alarms(pts, 0.9).epsilon == 0.5  # every one reaches it: the fewest alarms


def test_ties_go_to_the_fewest_new_failures_then_the_lowest_target():
    pts = [point(0.8, 0.99, 0.996, 0.1, new=0), point(0.8, 0.95, 0.996, 0.1, new=3),
           point(0.8, 0.98, 0.996, 0.1, new=0)]  # fmt: skip
    assert least_alarms(pts, 0.995).target == 0.98


def test_when_no_setting_reaches_the_goal_the_one_that_prevents_the_most():
    pts = [point(0.5, 0.9, 0.97, 0.02), point(0.8, 0.9, 0.98, 0.09), point(0.9, 0.9, 0.98, 0.05)]
    assert least_alarms(pts, 0.995).epsilon == 0.9  # 98% both; then the fewer alarms


def test_a_tradeoff_without_failures_is_refused():
    with pytest.raises(search.InputError, match="none of the 1,000 held-out towers failed"):
        least_alarms([point(0.8, 0.9, math.nan, 0.1, baseline=0)], 0.995)
    with pytest.raises(search.InputError, match="no trade-off point"):
        least_alarms([], 0.995)


# ------------------------------------------------------------- the closed loop


@pytest.fixture(scope="module")
def drops():
    return stacks_and_physics(3000, seed=5)


GRID = BalanceSelection(prevented=0.99, epsilons=(0.5, 0.8, 0.95), targets=(0.9, 0.99),
                        tradeoff_n=400)  # fmt: skip


def test_the_choice_is_the_rule_applied_to_every_point_of_the_grid(drops):
    train, physics = drops
    h = held_out_model(train, search.BalanceConfig("e1"), GRID)
    choice = threshold_choice(h.model, h.sample, GRID, physics)
    assert {(p.epsilon, p.target) for p in choice.points} == {
        (e, t)
        for e in GRID.epsilons
        for t in GRID.targets
        if t >= e  # a target below: none
    }
    assert choice.chosen == least_alarms(choice.points, GRID.prevented)
    assert choice.held_out_towers == len(h.sample) == 400
    reached = choice.chosen.prevented >= GRID.prevented
    assert ("no setting prevents" in choice.rule) is not reached


def test_the_held_out_towers_are_every_fifth_by_sample_whatever_the_row_order(drops):
    train, physics = drops
    h = held_out_model(train, search.BalanceConfig("e1"), GRID)
    assert set(h.held["sample"]) == {s for s in train["sample"] if s % 5 == 0}
    assert h.sample["sample"].tolist() == sorted(h.held["sample"])[:400]
    shuffled = train.sample(frac=1.0, random_state=3)
    a = choose_balance_thresholds(train, search.BalanceConfig("e1"), GRID, physics)
    b = choose_balance_thresholds(shuffled, search.BalanceConfig("e1"), GRID, physics)
    assert a[1].chosen == b[1].chosen
    assert a[0]["fit"] == b[0]["fit"] == 2400


# ------------------------------------------------------------------ the final model


def test_the_final_model_learns_every_tower_and_stores_the_choice(drops):
    train, physics = drops
    grid = BalanceSelection(prevented=0.99, epsilons=(0.5, 0.8), targets=(0.9,),
                            tradeoff_n=300, noises=("xy=2mm",), noise_epsilons=(0.9, 0.99),
                            noise_targets=(0.99,))  # fmt: skip
    chosen = search.select_balance(train, search.BalanceConfig("e1"), grid, physics)
    c = chosen.thresholds.chosen
    assert (chosen.model.options.epsilon, chosen.model.options.target) == (c.epsilon, c.target)
    assert chosen.model.meta["n_rows"] == len(train) == 3000
    (under,) = chosen.noise_thresholds
    stored = chosen.model.options_for(search.Noise(xy=0.002))
    assert (stored.epsilon, stored.target) == (under.chosen.epsilon, under.chosen.target)
    record = chosen.to_json()
    assert record["fingerprint"] == chosen.model.fingerprint
    assert record["noise_thresholds"][0]["noise"] == {"xy": 0.002, "drop": 0.0}
    assert record["held_out"]["fit"] == 2400


@pytest.mark.parametrize(
    ("changes", "words"),
    [
        ({"epsilons": (0.5, 0.5)}, "epsilons"),
        ({"prevented": 0}, "prevented must be in (0, 1]"),
        ({"noises": ("xy=0mm",)}, "each with some noise"),
        ({"noise_seed": -1}, "noise_seed must be an integer >= 0"),
    ],
)
def test_a_bad_grid_is_refused_in_one_line(changes, words):
    with pytest.raises(search.InputError) as err:
        BalanceSelection(**changes)
    assert words in str(err.value) and "\n" not in str(err.value)
