"""The closed-loop trade-off on held-out *training* towers, shared by every model kind's choice.

The training towers are split by sample index (:func:`holdout`: every ``every``-th one held
out), so the split is the same for any data set of the same seed. :func:`prediction_scores`
scores a source's predictions of held-out towers at each flag threshold, and its log loss (no
simulation needed); :func:`tradeoff` runs the closed loop on held-out towers for a grid of flag
thresholds, correction targets and least supports, every corrected plan simulated once
(:class:`MemoSimulator`), one :class:`Point` per setting; :func:`choose` is the paper model's
rule that picks one (:func:`search.least_alarms` the balance model's), recorded as a
:class:`ThresholdChoice`. :func:`parse_values` reads a grid from text.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from search.core.errors import InputError
from search.core.options import SearchOptions
from search.evaluation.closed_loop import Simulator
from search.evaluation.scoring import _changed, score, test_plans
from stackfix.values import whole_numbers

__all__ = [
    "MemoSimulator",
    "Point",
    "ThresholdChoice",
    "choose",
    "holdout",
    "parse_values",
    "prediction_scores",
    "MIN_EACH",
    "enough_held_out",
    "enough_towers",
    "some_failure",
    "tradeoff",
]

#: The fewest held-out towers that stood, and that failed, a choice may rest on.
MIN_EACH = 30


def holdout(frame: pd.DataFrame, every: int = 5) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Split towers by sample index into the rows to learn from and the rows held out.

    Parameters
    ----------
    frame
        Towers with a ``sample`` column.
    every
        Every ``every``-th sample (``sample % every == 0``) is held out.

    Returns
    -------
    (train, held) : tuple of pandas.DataFrame

    Examples
    --------
    >>> import pandas as pd
    >>> train, held = holdout(pd.DataFrame({"sample": range(10)}))
    >>> held["sample"].tolist(), len(train)
    ([0, 5], 8)
    """
    if "sample" not in frame.columns:
        msg = "holding out by sample index needs a 'sample' column"
        raise InputError(msg)
    if isinstance(every, bool) or not isinstance(every, int) or every < 2:
        msg = f"every must be an integer >= 2, got {every!r}"
        raise InputError(msg)
    held = whole_numbers(frame["sample"], "sample", "the training towers", InputError) % every == 0
    return frame[~held].reset_index(drop=True), frame[held].reset_index(drop=True)


def prediction_scores(source, frame: pd.DataFrame, epsilons: Sequence[float]) -> dict:
    """Prediction quality on towers with known outcomes (no simulation).

    Parameters
    ----------
    source
        A model or a lookup table (:class:`search.core.query.Source`).
    frame
        Towers with the source's treatment columns and its goal variable.
    epsilons
        Flag thresholds to score at (:meth:`search.SearchOptions.flags`).

    Returns
    -------
    dict
        ``{"log_loss", "n", "by_epsilon": [{"epsilon", "false_alarm_rate",
        "missed_failure_rate", "flagged"}, ...]}``; a tower stands when its goal variable is 1.

    Examples
    --------
    >>> import pandas as pd
    >>> from search.paper.synthetic import E1_SIZES, random_model
    >>> model = random_model(1, E1_SIZES, seed=11)
    >>> frame = pd.DataFrame({"xOff_1": [0.0, 0.02], "yOff_1": [0.0, 0.0]})
    >>> frame["dropOff_1"], frame["onTop_1"] = 0.01, [1, 0]
    >>> prediction_scores(model, frame, [0.6])["by_epsilon"][0]["flagged"]
    1
    """
    goal = source.goal.variable
    ok = (frame[goal] == 1).fillna(False).to_numpy(dtype=bool)
    space = source.space
    p = source.p_of(space.states_of({n: frame[n].to_numpy(dtype=np.float64) for n in space.names}))
    q = np.clip(np.nan_to_num(p, nan=0.5), 1e-6, 1 - 1e-6)
    log_loss = float(-np.mean(np.where(ok, np.log(q), np.log1p(-q))))
    rows = []
    for eps in epsilons:
        flag = SearchOptions(epsilon=eps).flags(p)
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
    noise=None,
    noise_seed: int = 0,
) -> list[Point]:
    """The closed loop (whole-plan mode) on ``frame`` for every (epsilon, target, support).

    One table is built per (target, support) and serves every epsilon (its corrections do not
    depend on epsilon); only one table is in memory at a time (tens of millions of states
    each), and every corrected plan of every setting is simulated together, once.

    Parameters
    ----------
    model
        The correction model.
    frame
        Towers with known outcomes (held-out training towers).
    simulate
        The simulator of corrected plans.
    epsilons, targets, min_supports
        The grid; a target of None is the flag threshold itself (the paper's rule), and
        settings with target < epsilon are skipped.
    build_table
        ``build_table(model, fixed=..., evidence=..., options=..., progress=...)``; default
        :func:`search.build_table`.
    progress
        Called before each table is built and before the simulation.
    noise, noise_seed
        A robot's hand of this execution noise (:class:`search.Noise`): the policy answers
        under it, and every plan, corrected or not, is executed with it (the same draws for a
        tower whatever its plan, seeded by ``noise_seed``), the uncorrected baseline included.

    Returns
    -------
    list of Point

    Examples
    --------
    >>> from search.evaluation.synthetic import stacks_and_physics
    >>> train, physics = stacks_and_physics(3000)
    >>> from search.paper.config import LearnConfig
    >>> from search.paper.learning import learn
    >>> model, _ = learn(train, LearnConfig("e1"))
    >>> points = tradeoff(model, train.head(300), physics, epsilons=[0.5, 0.8])
    >>> [(p.epsilon, p.target, round(p.prevented, 3)) for p in points]
    [(0.5, 0.5, 0.987), (0.8, 0.8, 0.987)]
    """
    from search.core.noise import parse_noise
    from search.evaluation.closed_loop import _Hand

    step = progress or (lambda _text: None)
    plans, base, _ = test_plans(frame)
    names = list(model.space.names)
    samples = plans["sample"].to_numpy()
    values = {n: plans[n].to_numpy(dtype=np.float64) for n in names}
    noise = parse_noise(noise)
    hand = _Hand(noise, noise_seed, samples)
    asked = model.options if noise.is_zero else model.options_for(noise)
    keys: dict[tuple[float, int], list[float]] = {}
    for tau in targets:
        for m in min_supports:
            for eps in epsilons:
                t = float(eps if tau is None else tau)
                if t >= eps:
                    keys.setdefault((round(t, 12), int(m)), []).append(float(eps))
    decisions = []
    for (t, m), eps_list in keys.items():
        step(f"corrections for target {t:g}, least support {m}")
        options = asked.replace(epsilon=min(eps_list), target=t, min_support=m)
        table = model.policy(options, build=build_table)
        for eps in sorted(set(eps_list)):
            ans = table.with_options(epsilon=eps).answers(values)
            unreached = int((ans.needs & ~ans.reached).sum())
            decisions.append((eps, t, m, ans.corrected, ans.needs, unreached))
        del table
    memo = MemoSimulator(simulate)

    def executed(corrected, rows):
        done = hand(corrected)
        part = pd.DataFrame({n: done[n][rows] for n in names})
        part["sample"] = samples[rows]
        return part

    everyone = np.ones(len(samples), dtype=bool)
    wanted = [] if noise.is_zero else [executed(values, everyone)]
    for *_, corrected, _needs, _u in decisions:
        rows = _changed(values, corrected)
        if rows.any():
            wanted.append(executed(corrected, rows))
    if wanted:
        step("simulating every corrected plan once")
        memo.prefetch(pd.concat(wanted, ignore_index=True))
    if not noise.is_zero:  # the baseline: the uncorrected plans as the hand executes them
        base = _outcomes(memo(executed(values, everyone)))
    points = []
    for eps, t, m, corrected, needs, unreached in decisions:
        rows = _changed(values, corrected)
        after = base.copy()
        if rows.any():
            after[rows] = _outcomes(memo(executed(corrected, rows)))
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


def _outcomes(sim: pd.DataFrame) -> np.ndarray:
    """(n, N) whether each stage stood, from a simulator's answer (``<NA>`` is a failure)."""
    tops = sorted((c for c in sim.columns if c.startswith("onTop_")), key=lambda c: int(c[6:]))
    return (sim[tops] == 1).fillna(False).to_numpy(dtype=bool)


def choose(
    points: Sequence[Point],
    *,
    epsilon: float | None = None,
    max_false_alarms: float | None = None,
    min_each: int = MIN_EACH,
) -> Point:
    """The rule that picks a setting of the trade-off.

    The most failures prevented, then the fewest new failures, the fewest changed plans, the
    lowest target.

    Parameters
    ----------
    points
        The trade-off's points (:func:`tradeoff`).
    epsilon
        Choose among the points at this flag threshold only.
    max_false_alarms
        Choose among the points with at most this false-alarm rate only.
    min_each
        The fewest held-out towers that stood, and that failed, the choice may rest on
        (:func:`enough_towers`).

    Returns
    -------
    Point

    Raises
    ------
    InputError
        When no point satisfies the constraints.

    Examples
    --------
    >>> setting = ((0.8, 0.9), (0.9, 0.95))  # (target, failures prevented)
    >>> pts = [Point(0.8, t, 0, p, 0.1, 0.0, 0, 0, 40, 5, 100) for t, p in setting]
    >>> choose(pts, epsilon=0.8).target
    0.9
    """
    enough_towers(points, min_each)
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


def enough_towers(points: Sequence[Point], min_each: int = MIN_EACH) -> None:
    """Refuse a choice whose held-out towers hold fewer than ``min_each`` that failed or that
    stood (without correction): its prevention or its false alarms would rest on a handful of
    towers. ``min_each`` 0 forces a choice (a trade-off with no failure is still refused).

    Examples
    --------
    >>> enough_towers([Point(0.8, 0.9, 0, 1.0, 0.0, 0.0, 0, 0, 76, 10, 80)])
    ... # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    search.core.errors.InputError: the choice would rest on 80 held-out towers, 76 that failed...
    """
    some_failure(points)
    n, failed = points[0].n, points[0].baseline_failures
    if min(failed, n - failed) < min_each:
        msg = (
            f"the choice would rest on {n:,} held-out towers, {failed:,} that failed and "
            f"{n - failed:,} that stood: it needs at least {min_each} of each; hold out more "
            "towers (--tradeoff-n) or give more towers, or force it (--min-each 0)"
        )
        raise InputError(msg)


def enough_held_out(frame: pd.DataFrame, min_each: int = MIN_EACH) -> None:
    """:func:`enough_towers` from the held-out towers' own outcomes, before any correction is
    simulated (their uncorrected outcomes are known when they are executed as planned)."""
    if min_each <= 0:
        return
    _, base, _ = test_plans(frame)
    failed = int((~base.all(axis=1)).sum())
    point = Point(0.0, 0.0, 0, math.nan, math.nan, math.nan, 0, 0, failed, 0, len(base))
    enough_towers([point], min_each)


def some_failure(points: Sequence[Point]) -> None:
    """Refuse a trade-off with nothing to prevent: no point, or held-out towers that all stood.

    Examples
    --------
    >>> some_failure([Point(0.8, 0.9, 0, math.nan, 0.1, math.nan, 0, 0, 0, 5, 100)])
    ... # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    search.core.errors.InputError: none of the 100 held-out towers failed: the trade-off has no...
    """
    if not points:
        msg = "no trade-off point to choose from"
        raise InputError(msg)
    if all(p.baseline_failures == 0 for p in points):
        msg = (
            f"none of the {points[0].n:,} held-out towers failed: the trade-off has no failure "
            "to prevent; hold out more towers (--tradeoff-n) or use towers that fail"
        )
        raise InputError(msg)


@dataclass(frozen=True)
class ThresholdChoice:
    """Step 2's outcome: the trade-off's points and the setting chosen."""

    rule: str
    held_out_towers: int
    points: tuple[Point, ...]
    chosen: Point

    @property
    def options(self) -> SearchOptions:
        """The chosen setting as the search options a model stores."""
        c = self.chosen
        return SearchOptions(c.epsilon, c.target, c.min_support)

    def to_json(self) -> dict[str, Any]:
        return {
            "rule": self.rule,
            "held_out_towers": self.held_out_towers,
            "points": [p.to_json() for p in self.points],
            "chosen": self.chosen.to_json(),
        }

    @classmethod
    def from_json(cls, obj: dict[str, Any]) -> ThresholdChoice:
        return cls(
            obj["rule"],
            obj["held_out_towers"],
            tuple(Point(**p) for p in obj["points"]),
            Point(**obj["chosen"]),
        )


def _whole_numbers(config, names: Sequence[str]) -> None:
    """Each field of ``names`` a whole number: ``tradeoff_n`` at least 1, the others 2."""
    for name in names:
        v = getattr(config, name)
        low = {"tradeoff_n": 1, "min_each": 0}.get(name, 2)
        if isinstance(v, bool) or not isinstance(v, int) or v < low:
            msg = f"{name}={v!r}: expected a whole number >= {low}"
            raise InputError(msg)


def _distinct(name: str, values, option: str, *, allow_none: bool = False) -> tuple:
    """``values`` checked as the search option ``option`` each, none given twice."""
    out = []
    for v in values:
        x = None if (allow_none and v is None) else SearchOptions.check(option, v)
        if x in out:
            msg = f"{name}: {v!r} given twice"
            raise InputError(msg)
        out.append(x)
    if not out:
        msg = f"{name}: give at least one value"
        raise InputError(msg)
    return tuple(out)


def parse_values(text: str, *, targets: bool = False) -> tuple:
    """Numbers from comma-separated text; with ``targets``, ``eps`` is None (follow epsilon).

    Examples
    --------
    >>> parse_values("eps,0.9", targets=True)
    (None, 0.9)
    """
    out = []
    for v in str(text).split(","):
        v = v.strip()
        if not v:
            continue
        if targets and v == "eps":
            out.append(None)
            continue
        try:
            out.append(int(v) if v.lstrip("-").isdigit() else float(v))
        except ValueError:
            msg = f"{v!r} is not a number" + (" (or 'eps')" if targets else "")
            raise InputError(msg) from None
    return tuple(out)
