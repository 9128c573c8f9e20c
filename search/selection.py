"""Choosing a model and its thresholds on held-out *training* towers, never on the test set.

The training towers are split by sample index (every ``every``-th one held out), so the split
is the same for any data set of the same seed. Three tools:

* :func:`prediction_scores` (and :func:`compare_learners` for many learning configurations):
  how a model predicts held-out towers (false alarms among those
  that stood, missed failures among those that fell, at each flag threshold, and the log
  loss): no simulation needed, so every candidate model can be scored;
* :func:`tradeoff`: the closed loop on held-out towers for a grid of flag thresholds, correction
  targets and least supports: every corrected plan is simulated once (a plan's outcome does
  not depend on which setting proposed it) and each setting scored by
  :func:`search.evaluate`, giving failures prevented against false alarms;
* :func:`choose`: the rule that picks a setting from those points.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from search.batch import table_answers
from search.closed_loop import Simulator, score, test_plans
from search.errors import InputError
from search.learn_config import LearnConfig

__all__ = [
    "MemoSimulator",
    "Point",
    "choose",
    "compare_learners",
    "holdout",
    "prediction_scores",
    "tradeoff",
]


def holdout(frame: pd.DataFrame, every: int = 5) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``(train, held)``: the rows whose ``sample % every == 0`` are held out."""
    if "sample" not in frame.columns:
        msg = "holding out by sample index needs a 'sample' column"
        raise InputError(msg)
    if isinstance(every, bool) or not isinstance(every, int) or every < 2:
        msg = f"every must be an integer >= 2, got {every!r}"
        raise InputError(msg)
    held = frame["sample"].to_numpy() % every == 0
    return frame[~held].reset_index(drop=True), frame[held].reset_index(drop=True)


def _p_of(source, frame: pd.DataFrame) -> np.ndarray:
    """P(goal) of each row's plan under a model or a table (its treatments' intervals)."""
    space = source.space
    grid = np.asarray(
        source.success_grid()
        if hasattr(source, "success_grid")
        else np.asarray(source.p).reshape(space.shape)
    )
    idx = tuple(
        np.searchsorted(
            np.asarray(space.edges[i][1:-1]), frame[n].to_numpy(dtype=np.float64), side="left"
        )
        for i, n in enumerate(space.names)
    )
    return grid[idx]


def prediction_scores(source, frame: pd.DataFrame, epsilons: Sequence[float]) -> dict:
    """Prediction quality on towers with known outcomes (no simulation).

    Returns ``{"log_loss", "n", "by_epsilon": [{"epsilon", "false_alarm_rate",
    "missed_failure_rate", "flagged"}, ...]}``; a tower stands when its goal variable is 1.
    """
    goal = source.goal.variable
    ok = (frame[goal] == 1).fillna(False).to_numpy(dtype=bool)
    p = _p_of(source, frame)
    q = np.clip(np.nan_to_num(p, nan=0.5), 1e-6, 1 - 1e-6)
    log_loss = float(-np.mean(np.where(ok, np.log(q), np.log1p(-q))))
    rows = []
    for eps in epsilons:
        flag = ~(p > eps)
        rows.append(
            {
                "epsilon": float(eps),
                "false_alarm_rate": float(flag[ok].mean()) if ok.any() else math.nan,
                "missed_failure_rate": float((~flag)[~ok].mean()) if (~ok).any() else math.nan,
                "flagged": int(flag.sum()),
            }
        )
    return {"log_loss": log_loss, "n": len(frame), "by_epsilon": rows}


class MemoSimulator:
    """A simulator that runs each distinct plan once: outcomes are kept by plan.

    :meth:`prefetch` simulates all unseen plans of many settings in one call (one batch for
    the simulator's worker processes); calls then answer from memory.
    """

    def __init__(self, simulate: Simulator) -> None:
        self.simulate = simulate
        self._known: dict[bytes, np.ndarray] = {}
        self.simulated = 0

    @staticmethod
    def _keys(plans: pd.DataFrame, names: Sequence[str]) -> list[bytes]:
        arr = np.ascontiguousarray(plans[list(names)].to_numpy(dtype=np.float64))
        return [row.tobytes() for row in arr]

    def prefetch(self, plans: pd.DataFrame) -> None:
        names = [c for c in plans.columns if c != "sample"]
        keys = self._keys(plans, names)
        new, seen = [], set()
        for i, k in enumerate(keys):
            if k not in self._known and k not in seen:
                seen.add(k)
                new.append(i)
        if not new:
            return
        batch = plans.iloc[new][names].reset_index(drop=True)
        batch["sample"] = np.arange(len(batch), dtype=np.int64)
        out = self.simulate(batch).set_index("sample").sort_index()
        tops = [c for c in out.columns if c.startswith("onTop_")]
        values = out[tops].to_numpy()
        for j, i in enumerate(new):
            self._known[keys[i]] = values[j]
        self.simulated += len(new)
        self._tops = tops

    def __call__(self, plans: pd.DataFrame) -> pd.DataFrame:
        self.prefetch(plans)
        names = [c for c in plans.columns if c != "sample"]
        rows = np.stack([self._known[k] for k in self._keys(plans, names)])
        out = pd.DataFrame(
            {t: pd.array(rows[:, i], dtype="Int8") for i, t in enumerate(self._tops)}
        )
        out["sample"] = plans["sample"].to_numpy()
        return out


@dataclass(frozen=True)
class Point:
    """One setting of the trade-off and its closed-loop score on held-out towers."""

    epsilon: float
    target: float
    min_support: int
    prevented: float
    false_alarm_rate: float
    missed_failure_rate: float
    new_failures: int
    failures: int
    baseline_failures: int
    changed: int
    n: int

    def to_json(self) -> dict:
        return dict(self.__dict__)


def tradeoff(
    model,
    frame: pd.DataFrame,
    simulate: Simulator,
    *,
    epsilons: Sequence[float],
    targets: Sequence[float | None] = (None,),
    min_supports: Sequence[int] = (0,),
    build_table: Callable | None = None,
    progress: Callable[[str], None] | None = None,
) -> list[Point]:
    """The closed loop (whole-plan mode) on ``frame`` for every (epsilon, target, support).

    ``targets`` holds correction targets (``None``: the flag threshold itself, the paper's
    rule); settings with target < epsilon are skipped. One table is built per (target,
    support) and serves every epsilon (its corrections do not depend on epsilon); only one
    table is in memory at a time (tens of millions of states each), and every corrected plan
    of every setting is simulated together, once.
    """
    from search.table import build_table as default_build

    build = build_table or (lambda m, **kw: default_build(m, **kw))
    step = progress or (lambda _text: None)
    plans, base, _ = test_plans(frame)
    names = list(model.space.names)
    samples = plans["sample"].to_numpy()
    values = {n: plans[n].to_numpy(dtype=np.float64) for n in names}
    keys: dict[tuple[float, int], list[float]] = {}
    for tau in targets:
        for m in min_supports:
            for eps in epsilons:
                t = float(eps if tau is None else tau)
                if t >= eps:
                    keys.setdefault((round(t, 12), int(m)), []).append(float(eps))
    decisions = []
    for (t, m), eps_list in keys.items():
        step(f"table: target {t:g}, least support {m}")
        table = build(model, epsilon=min(eps_list), target=t, min_support=m)
        for eps in sorted(set(eps_list)):
            ans = table_answers(table.with_options(epsilon=eps), values)
            unreached = int((ans.needs & ~ans.reached).sum())
            decisions.append((eps, t, m, ans.corrected, ans.needs, unreached))
        del table
    memo = MemoSimulator(simulate)
    wanted = []
    for *_, corrected, _needs, _u in decisions:
        rows = np.zeros(len(samples), dtype=bool)
        for n in names:
            rows |= corrected[n] != values[n]
        if rows.any():
            part = pd.DataFrame({n: corrected[n][rows] for n in names})
            part["sample"] = samples[rows]
            wanted.append(part)
    if wanted:
        step("simulating every corrected plan once")
        memo.prefetch(pd.concat(wanted, ignore_index=True))
    points = []
    for eps, t, m, corrected, needs, unreached in decisions:
        rows = np.zeros(len(samples), dtype=bool)
        for n in names:
            rows |= corrected[n] != values[n]
        after = base.copy()
        if rows.any():
            part = pd.DataFrame({n: corrected[n][rows] for n in names})
            part["sample"] = samples[rows]
            sim = memo(part)
            tops = [c for c in sim.columns if c.startswith("onTop_")]
            after[rows] = (sim[tops] == 1).fillna(False).to_numpy(dtype=bool)
        ev = score("plan", frame, samples, base, values, corrected, after, needs, ~needs, unreached)
        points.append(
            Point(
                eps,
                t,
                m,
                ev.prevented,
                ev.false_alarm_rate,
                ev.missed_failure_rate,
                ev.new_failures,
                ev.failures,
                ev.baseline_failures,
                ev.changed,
                ev.n,
            )
        )
    return points


def choose(
    points: Sequence[Point], *, epsilon: float | None = None, max_false_alarms: float | None = None
) -> Point:
    """The most failures prevented (then the fewest new failures, the fewest changed plans,
    the lowest target), among the points at ``epsilon`` (if given) and with at most
    ``max_false_alarms`` (if given)."""
    pool = [
        p
        for p in points
        if (epsilon is None or math.isclose(p.epsilon, epsilon))
        and (max_false_alarms is None or p.false_alarm_rate <= max_false_alarms)
    ]
    if not pool:
        msg = "no trade-off point satisfies the constraints"
        raise InputError(msg)
    return max(pool, key=lambda p: (p.prevented, -p.new_failures, -p.changed, -p.target))


def compare_learners(
    train: pd.DataFrame,
    held: pd.DataFrame,
    configs: Sequence[LearnConfig],
    *,
    epsilons: Sequence[float] = (0.8,),
    progress: Callable[[str], None] | None = None,
) -> list[dict]:
    """Learn one model per configuration on ``train`` and score its predictions on ``held``
    (:func:`prediction_scores`).

    Returns one record per configuration: the configuration, the held-out log loss and
    rates, the arcs and the number of states.
    """
    from search.learning import learn

    step = progress or (lambda _text: None)
    out = []
    for cfg in configs:
        step(f"learning {cfg.to_json()}")
        model, report = learn(train, cfg)
        scores = prediction_scores(model, held, epsilons)
        out.append(
            {
                "config": cfg.to_json(),
                **scores,
                "arcs": [list(a) for a in report.arcs],
                "states": model.space.size,
                "latent": list(model.latent),
            }
        )
    return out
