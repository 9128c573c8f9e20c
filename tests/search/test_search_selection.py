"""Choosing on held-out training towers: scores, the shared-simulation trade-off, the rule."""

from __future__ import annotations

import numpy as np
import pytest

from search.core.errors import InputError
from search.evaluation.closed_loop import evaluate
from search.evaluation.tradeoff import (
    MemoSimulator,
    Point,
    choose,
    holdout,
    prediction_scores,
    tradeoff,
)
from search.paper.config import LearnConfig
from search.paper.learning import learn
from search.paper.table.build import build_table
from tests.search.helpers import Physics, towers


@pytest.fixture(scope="module")
def split():
    frame = towers(24_000, 3, seed=31)
    train, held = holdout(frame)
    model, _ = learn(train, LearnConfig("e2"))
    return model, held


def test_holdout_is_by_sample_index():
    frame = towers(1_000, 1, seed=1)
    train, held = holdout(frame, every=4)
    assert (held["sample"] % 4 == 0).all() and (train["sample"] % 4 != 0).all()
    assert len(train) + len(held) == 1_000
    with pytest.raises(InputError, match="every"):
        holdout(frame, every=1)


def test_prediction_scores_count_by_hand(split):
    model, held = split
    got = prediction_scores(model, held, [0.3, 0.6])
    grid = model.success_grid()
    space = model.space
    p = np.array([grid[space.state_of({n: r[n] for n in space.names})] for _, r in held.iterrows()])
    ok = (held["onTop_3"] == 1).to_numpy()
    for row in got["by_epsilon"]:
        flag = ~(p > row["epsilon"])
        assert row["false_alarm_rate"] == pytest.approx(flag[ok].mean())
        assert row["missed_failure_rate"] == pytest.approx((~flag)[~ok].mean())
    q = np.clip(p, 1e-6, 1 - 1e-6)
    assert got["log_loss"] == pytest.approx(-np.mean(np.where(ok, np.log(q), np.log1p(-q))))


def test_tradeoff_equals_separate_evaluations_and_simulates_each_plan_once(split):
    model, held = split
    physics = Physics()
    points = tradeoff(
        model, held, physics, epsilons=[0.2, 0.4], targets=[None, 0.5], min_supports=[0, 30]
    )
    assert {(p.epsilon, p.target, p.min_support) for p in points} == {
        (0.2, 0.2, 0),
        (0.4, 0.4, 0),
        (0.2, 0.5, 0),
        (0.4, 0.5, 0),
        (0.2, 0.2, 30),
        (0.4, 0.4, 30),
        (0.2, 0.5, 30),
        (0.4, 0.5, 30),
    }
    assert len(physics.calls) == 1  # every corrected plan in one batch
    asked = physics.calls[0].drop(columns="sample")
    assert not asked.duplicated().any()
    for p in points:
        table = build_table(model, epsilon=p.epsilon, target=p.target, min_support=p.min_support)
        ev = evaluate(table, held, Physics())
        assert (p.prevented, p.false_alarm_rate, p.new_failures, p.changed) == (
            ev.prevented,
            ev.false_alarm_rate,
            ev.new_failures,
            ev.changed,
        )


def test_memo_simulator_answers_from_memory():
    physics = Physics()
    memo = MemoSimulator(physics)
    frame = towers(50, 2, seed=3)
    plans = frame[[c for c in frame.columns if not c.startswith("onTop")]]
    first = memo(plans).set_index("sample").sort_index()
    again = memo(plans.iloc[::-1]).set_index("sample").sort_index()
    assert len(physics.calls) == 1 and memo.simulated == 50
    assert first.equals(again)


def test_choose_follows_the_rule():
    def pt(eps, tau, prevented, fa, new=0, changed=10):
        return Point(eps, tau, 0, prevented, fa, 0.0, new, 0, 40, changed, 100)

    points = [
        pt(0.8, 0.8, 0.95, 0.3),
        pt(0.8, 0.9, 0.97, 0.3),
        pt(0.8, 0.95, 0.97, 0.3, new=1),
        pt(0.9, 0.95, 0.99, 0.5),
    ]
    assert choose(points, epsilon=0.8).target == 0.9
    assert choose(points).epsilon == 0.9
    assert choose(points, max_false_alarms=0.4).target == 0.9
    with pytest.raises(InputError, match="no trade-off point"):
        choose(points, max_false_alarms=0.1)


def test_no_choice_rests_on_a_handful_of_towers():
    """Fewer than 30 held-out towers that stood, or that failed: refused in one line naming
    the counts, for both rules, unless forced."""
    from search.balance.selection import least_alarms

    def pts(n, failed):
        return [Point(e, 0.9, 0, 1.0, 0.0, 0.0, 0, 0, failed, 1, n) for e in (0.3, 0.9)]

    for n, failed in ((80, 76), (80, 4), (59, 30)):
        for rule in (lambda p: choose(p), lambda p: least_alarms(p, 0.995)):
            with pytest.raises(
                InputError,
                match=rf"{n} held-out towers, {failed} that failed "
                rf"and {n - failed} that stood: it needs at least 30 of each",
            ):
                rule(pts(n, failed))
    assert choose(pts(60, 30)).epsilon in (0.3, 0.9)  # 30 of each: enough
    assert least_alarms(pts(80, 76), 0.995, min_each=0).epsilon == 0.3  # forced
