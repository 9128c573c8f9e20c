"""Choosing a model and its thresholds on held-out *training* towers, never on the test set.

The training towers are split by sample index (every ``every``-th one held out), so the split
is the same for any data set of the same seed. The recipe, :func:`select` (``stackfix choose``;
the experiment drivers run its steps and keep each one):

1. :func:`choose_learner`: learn one model per candidate configuration
   (:meth:`SelectionConfig.candidates`: discretization method and interval count, structure on
   the paper's quantile intervals, stage-aware tests for towers, latent balance causes) on the
   rest and keep the one with the lowest held-out log loss (a proper scoring rule: the best
   calibrated and sharpest probabilities, before any threshold is chosen);
2. :func:`choose_thresholds`: with that configuration, the closed loop on the first
   ``tradeoff_n`` held-out towers for a grid of flag thresholds, correction targets and least
   supports (:func:`tradeoff`, every corrected plan simulated once); at the flag threshold
   ``epsilon`` keep the setting that prevents the most failures (:func:`choose`);
3. :func:`final_model`: the chosen configuration learned on every training tower, with the
   chosen thresholds stored in it (its tables need no further option).

The tools underneath: :func:`holdout`, :func:`prediction_scores` (how a model predicts held-out
towers at each flag threshold, and its log loss: no simulation needed) and
:func:`compare_learners` (many configurations).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, fields
from typing import Any

import numpy as np
import pandas as pd

from search.closed_loop import Simulator, score, test_plans
from search.core.errors import InputError
from search.core.options import SearchOptions
from search.paper.config import LearnConfig, default_intervals

__all__ = [
    "LearnerChoice",
    "MemoSimulator",
    "Point",
    "Selected",
    "SelectionConfig",
    "ThresholdChoice",
    "choose",
    "choose_learner",
    "choose_thresholds",
    "compare_learners",
    "describe",
    "final_model",
    "holdout",
    "prediction_scores",
    "select",
    "tradeoff",
]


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
    held = frame["sample"].to_numpy() % every == 0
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
    >>> from tests.search.models import E1_SIZES, make_model
    >>> model = make_model(1, E1_SIZES, seed=11)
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
        ``build_table(model, **options)``; default :func:`search.build_table`.
    progress
        Called before each table is built and before the simulation.

    Returns
    -------
    list of Point

    Examples
    --------
    >>> from tests.search.synth import stacks_and_physics
    >>> train, physics = stacks_and_physics(3000)
    >>> from search.paper.learning import learn
    >>> model, _ = learn(train, LearnConfig("e1"))
    >>> points = tradeoff(model, train.head(300), physics, epsilons=[0.5, 0.8])
    >>> [(p.epsilon, p.target, round(p.prevented, 3)) for p in points]
    [(0.5, 0.5, 0.987), (0.8, 0.8, 0.987)]
    """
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
        step(f"corrections for target {t:g}, least support {m}")
        table = model.table(epsilon=min(eps_list), target=t, min_support=m, build=build_table)
        for eps in sorted(set(eps_list)):
            ans = table.with_options(epsilon=eps).answers(values)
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
    >>> pts = [Point(0.8, t, 0, p, 0.1, 0.0, 0, 0, 10, 5, 100) for t, p in setting]
    >>> choose(pts, epsilon=0.8).target
    0.9
    """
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
    """Learn one model per configuration on ``train`` and score its predictions on ``held``.

    Parameters
    ----------
    train, held
        The towers to learn from and the towers held out.
    configs
        The learning configurations.
    epsilons
        Flag thresholds of the scores (:func:`prediction_scores`).
    progress
        Called before each configuration is learned.

    Returns
    -------
    list of dict
        One record per configuration: the configuration, the held-out log loss and rates, the
        arcs, the number of states and the latent causes.

    Examples
    --------
    >>> from tests.search.synth import stacks_and_physics
    >>> train, physics = stacks_and_physics(3000)
    >>> fit, held = holdout(train)
    >>> [round(r["log_loss"], 3) for r in compare_learners(fit, held, [LearnConfig("e1")])]
    [0.314]
    """
    from search.paper.learning import learn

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


def _whole_numbers(config, names: Sequence[str]) -> None:
    """Each field of ``names`` a whole number: ``tradeoff_n`` at least 1, the others 2."""
    for name in names:
        v = getattr(config, name)
        low = 1 if name == "tradeoff_n" else 2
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


#: The recipe's grid for each of the paper's experiments (what the drivers run by default).
_EXPERIMENT_GRIDS: dict[str, dict[str, Any]] = {
    "e1": {
        "grid": (("quantile", (10,)), ("interval", (10,)), ("supervised", (4, 6, 8, 10))),
        "balance": (False, True),
        "targets": (None, 0.9, 0.95, 0.98),
        "min_supports": (0, 20),
        "tradeoff_n": 8_000,
    },
    "e2": {
        "grid": (("interval", (8, 10, 12)), ("supervised", (8, 10, 12))),
        "balance": (True,),
        # one table per target and support (tens of millions of states each): explicit
        # targets rather than one per flag threshold; 0.8 with epsilon 0.8 is the paper's rule
        "targets": (0.8, 0.9, 0.95, 0.98, 0.99, 0.995),
        "min_supports": (0, 100),
        "tradeoff_n": 10_000,
    },
}


@dataclass(frozen=True)
class SelectionConfig:
    """The held-out choice's candidates and grid, checked when made.

    Parameters
    ----------
    experiment
        ``"e1"`` or ``"e2"``.
    grid
        Candidate learners: ``(method, x/y interval counts)`` pairs, e.g.
        ``(("interval", (8, 10)), ("supervised", (10,)))`` (:func:`parse_grid` reads
        ``"interval:8,10;supervised:10"``).
    drop_intervals
        Intervals of every dropOff in every candidate.
    balance
        Try each candidate with (True) and/or without (False) latent balance causes.
    max_sx
        PC-stable's largest conditioning set in every candidate (None: no limit).
    supervised_candidates
        Candidate breaks of the supervised discretization: one per 0.06 mm over a 6 cm range,
        so that breaks can sit on the face edge, where the outcome changes within 0.2 mm.
    epsilon
        The flag threshold at which the learner is scored and the thresholds are chosen.
    epsilons, targets, min_supports
        The trade-off's grid (a target of None follows the flag threshold).
    tradeoff_n
        Held-out towers simulated for the trade-off (the first by sample index).
    every
        Every ``every``-th training tower is held out.

    Examples
    --------
    >>> cfg = SelectionConfig.for_experiment("e1", grid=parse_grid("interval:4,6"))
    >>> [describe(c) for c in cfg.candidates()]
    ['interval 4', 'interval 4, balance', 'interval 6', 'interval 6, balance']
    >>> SelectionConfig.for_experiment("e1", epsilons=(0.8, 0.8))
    Traceback (most recent call last):
    ...
    search.core.errors.InputError: epsilons: 0.8 given twice
    """

    experiment: str
    grid: tuple[tuple[str, tuple[int, ...]], ...]
    drop_intervals: int = 3
    balance: tuple[bool, ...] = (True,)
    max_sx: int | None = 2
    supervised_candidates: int = 1000
    epsilon: float = 0.8
    epsilons: tuple[float, ...] = (0.5, 0.6, 0.7, 0.8, 0.9, 0.95)
    targets: tuple[float | None, ...] = (None,)
    min_supports: tuple[int, ...] = (0,)
    tradeoff_n: int = 10_000
    every: int = 5

    def __post_init__(self) -> None:
        LearnConfig.check("experiment", self.experiment)
        grid = []
        for method, counts in self.grid:
            LearnConfig.check("discretization", method)
            ks = tuple(counts)
            if not ks or any(isinstance(k, bool) or not isinstance(k, int) or k < 2 for k in ks):
                msg = f"grid {method}:{counts!r}: expected interval counts >= 2"
                raise InputError(msg)
            grid.append((method, ks))
        if not grid:
            msg = "grid: give at least one candidate, e.g. interval:10"
            raise InputError(msg)
        object.__setattr__(self, "grid", tuple(grid))
        object.__setattr__(
            self, "balance", tuple(LearnConfig.check("balance", b) for b in self.balance)
        )
        LearnConfig.check("max_sx", self.max_sx)
        object.__setattr__(self, "epsilon", SearchOptions.check("epsilon", self.epsilon))
        epsilons = _distinct("epsilons", self.epsilons, "epsilon")
        targets = _distinct("targets", self.targets, "target", allow_none=True)
        supports = _distinct("min_supports", self.min_supports, "min_support")
        object.__setattr__(self, "epsilons", epsilons)
        object.__setattr__(self, "targets", targets)
        object.__setattr__(self, "min_supports", supports)
        _whole_numbers(self, ("drop_intervals", "supervised_candidates", "tradeoff_n", "every"))
        if self.epsilon not in self.epsilons:
            msg = f"epsilon {self.epsilon:g} is not among the trade-off's epsilons {self.epsilons}"
            raise InputError(msg)

    @classmethod
    def for_experiment(cls, experiment: str, **changes) -> SelectionConfig:
        """The recipe's grid for one of the paper's experiments, with ``changes``.

        Examples
        --------
        >>> SelectionConfig.for_experiment("e2").targets[:2]
        (0.8, 0.9)
        """
        if experiment not in _EXPERIMENT_GRIDS:
            msg = f"no default selection grid for experiment {experiment!r}; give grid=..."
            raise InputError(msg)
        return cls(experiment, **{**_EXPERIMENT_GRIDS[experiment], **changes})

    def candidates(self) -> list[LearnConfig]:
        """The learning configurations to compare, in grid order.

        Every candidate learns the structure on the paper's quantile intervals, with
        stage-aware tests for towers and at most ``max_sx`` conditioning variables, and
        ``drop_intervals`` intervals for every dropOff.
        """
        structure = default_intervals(self.experiment)
        towers = self.experiment != "e1" and len({t.rsplit("_", 1)[1] for t in structure}) > 1
        out = []
        for method, counts in self.grid:
            for k in counts:
                intervals = {
                    t: (self.drop_intervals if t.startswith("dropOff") else k) for t in structure
                }
                for bal in self.balance:
                    out.append(
                        LearnConfig(
                            self.experiment,
                            intervals,
                            discretization=method,
                            candidates=self.supervised_candidates
                            if method == "supervised"
                            else None,
                            structure_intervals=structure,
                            stage_aware=towers,
                            max_sx=self.max_sx,
                            balance=bal,
                        )
                    )
        return out

    def to_json(self) -> dict[str, Any]:
        """Every field, as :func:`dataclasses.asdict` gives it."""
        return asdict(self)


def parse_grid(text: str) -> tuple[tuple[str, tuple[int, ...]], ...]:
    """Candidate learners from text: ``"interval:8,10;supervised:10"``.

    Examples
    --------
    >>> parse_grid("interval:8,10;supervised:10")
    (('interval', (8, 10)), ('supervised', (10,)))
    """
    out = []
    for part in str(text).split(";"):
        if not part.strip():
            continue
        method, sep, counts = part.partition(":")
        try:
            ks = tuple(int(c) for c in counts.split(",") if c.strip())
        except ValueError:
            ks = ()
        if not sep or not ks:
            msg = f"grid {part.strip()!r} must look like METHOD:K[,K...], e.g. interval:8,10"
            raise InputError(msg)
        out.append((method.strip(), ks))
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


def describe(config: LearnConfig) -> str:
    """A candidate's short name: its discretization, x/y interval count and balance.

    Parameters
    ----------
    config
        A learning configuration.

    Returns
    -------
    str

    Examples
    --------
    >>> describe(LearnConfig("e1", {"xOff_1": 8, "yOff_1": 8, "dropOff_1": 3}, balance=True))
    'quantile 8, balance'
    """
    k = max(v for t, v in config.intervals.items() if not t.startswith("dropOff"))
    return f"{config.discretization} {k}" + (", balance" if config.balance else "")


@dataclass(frozen=True)
class LearnerChoice:
    """Step 1's outcome: every candidate's held-out scores and the one chosen."""

    rule: str
    held_out: int
    fit: int
    scores: tuple[dict[str, Any], ...]
    chosen: int
    config: LearnConfig

    @property
    def chosen_name(self) -> str:
        return self.scores[self.chosen]["name"]

    def to_json(self) -> dict[str, Any]:
        return {
            "rule": self.rule,
            "held_out": self.held_out,
            "fit": self.fit,
            "scores": list(self.scores),
            "chosen": self.chosen,
            "chosen_name": self.chosen_name,
            "config": self.config.to_json(),
        }

    @classmethod
    def from_json(cls, obj: dict[str, Any]) -> LearnerChoice:
        kw = {f.name: obj[f.name] for f in fields(cls)}
        kw["scores"] = tuple(kw["scores"])
        kw["config"] = LearnConfig.from_json(kw["config"])
        return cls(**kw)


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


def choose_learner(
    train: pd.DataFrame, selection: SelectionConfig, progress: Callable[[str], None] | None = None
) -> LearnerChoice:
    """Step 1: the candidate with the lowest held-out log loss (ties: the first).

    Parameters
    ----------
    train, selection
        The training towers (with ``sample``); the candidates, the flag threshold they are
        scored at and the hold-out.
    progress
        Called before each candidate is learned.

    Returns
    -------
    LearnerChoice
        Every candidate's held-out scores and name, the one chosen and its configuration.

    Examples
    --------
    >>> from tests.search.synth import stacks_and_physics
    >>> train, physics = stacks_and_physics(3000)
    >>> selection = SelectionConfig.for_experiment("e1", grid=parse_grid("interval:4,8"))
    >>> choose_learner(train, selection).chosen_name
    'interval 8, balance'
    """
    fit, held = holdout(train, selection.every)
    scores = compare_learners(
        fit, held, selection.candidates(), epsilons=[selection.epsilon], progress=progress
    )
    best = min(range(len(scores)), key=lambda i: (scores[i]["log_loss"], i))
    named = tuple({"name": describe(LearnConfig.from_json(s["config"])), **s} for s in scores)
    return LearnerChoice(
        "lowest held-out log loss",
        len(held),
        len(fit),
        named,
        best,
        LearnConfig.from_json(scores[best]["config"]),
    )


def choose_thresholds(
    train: pd.DataFrame,
    config: LearnConfig,
    simulate: Simulator,
    selection: SelectionConfig,
    *,
    progress: Callable[[str], None] | None = None,
) -> ThresholdChoice:
    """Step 2: the closed-loop trade-off on held-out training towers and the setting chosen.

    Parameters
    ----------
    train
        Every training tower; the model learns from those not held out, the trade-off runs
        on those held out.
    config
        The learner.
    simulate
        The simulator of corrected plans.
    selection
        The grid: the trade-off runs on the first ``selection.tradeoff_n`` held-out towers (by
        sample index) and :func:`choose` picks at ``selection.epsilon``.
    progress
        Called before each table is built and before the simulation.

    Returns
    -------
    ThresholdChoice
        Every point of the trade-off (:class:`Point`), the one chosen, and its search
        options (:attr:`ThresholdChoice.options`), which the final model stores.

    Examples
    --------
    >>> from tests.search.synth import stacks_and_physics
    >>> train, physics = stacks_and_physics(3000)
    >>> selection = SelectionConfig.for_experiment("e1", grid=parse_grid("interval:8"))
    >>> counts = {"xOff_1": 8, "yOff_1": 8, "dropOff_1": 3}
    >>> config = LearnConfig("e1", counts, discretization="interval")
    >>> choice = choose_thresholds(train, config, physics, selection)
    >>> choice.options
    SearchOptions(epsilon=0.8, target=0.8, min_support=0, tie_break=<TieBreak.FIRST: 'first'>)
    """
    from search.paper.learning import learn

    fit, held = holdout(train, selection.every)
    model, _ = learn(fit, config)
    sample = held.sort_values("sample").head(selection.tradeoff_n)
    points = tradeoff(
        model,
        sample,
        simulate,
        epsilons=list(selection.epsilons),
        targets=list(selection.targets),
        min_supports=list(selection.min_supports),
        progress=progress,
    )
    eps = selection.epsilon
    return ThresholdChoice(
        f"at epsilon {eps}: most failures prevented, then fewest new failures, fewest changed "
        "plans, lowest target",
        len(sample),
        tuple(points),
        choose(points, epsilon=eps),
    )


def final_model(train: pd.DataFrame, config: LearnConfig, options: SearchOptions):
    """Step 3: ``config`` learned on every training tower, with ``options`` stored in it.

    Parameters
    ----------
    train
        Every training tower.
    config
        The chosen learner.
    options
        The chosen search options (the defaults of the model's tables).

    Returns
    -------
    CorrectionModel

    Examples
    --------
    >>> from tests.search.synth import stacks_and_physics
    >>> train, physics = stacks_and_physics(3000)
    >>> model = final_model(train, LearnConfig("e1"), SearchOptions(epsilon=0.8, target=0.9))
    >>> model.options.target, model.meta["n_rows"]
    (0.9, 3000)
    """
    from search.paper.learning import learn

    return learn(train, config, options=options)[0]


@dataclass(frozen=True)
class Selected:
    """The whole held-out choice: the learner, the thresholds and the final model."""

    learner: LearnerChoice
    thresholds: ThresholdChoice
    model: Any = field(repr=False)

    def to_json(self) -> dict[str, Any]:
        return {
            "learner": self.learner.to_json(),
            "thresholds": self.thresholds.to_json(),
            "fingerprint": self.model.fingerprint,
        }


def select(
    train: pd.DataFrame,
    selection: SelectionConfig,
    simulate: Simulator,
    progress: Callable[[str], None] | None = None,
) -> Selected:
    """The recipe: steps 1-3 in order (see the module's description).

    :func:`choose_learner`, then :func:`choose_thresholds` with the learner chosen, then
    :func:`final_model` with both; ``stackfix choose`` is this on the command line.

    Parameters
    ----------
    selection
        The candidates and the trade-off's grid (:class:`SelectionConfig`).
    train, simulate
        The training towers (a data set read with ``mjxstack.read_dataset``) and the
        simulator of the trade-off's corrected plans (:data:`search.closed_loop.Simulator`)
        under their physics.
    progress
        Called with a short description before each step.

    Returns
    -------
    Selected
        The choices and the model, learned on every training tower with the chosen options.

    Examples
    --------
    >>> from tests.search.synth import stacks_and_physics
    >>> train, physics = stacks_and_physics(3000)
    >>> grid = dict(grid=parse_grid("interval:8"), targets=(None, 0.9), tradeoff_n=300)
    >>> chosen = select(train, SelectionConfig.for_experiment("e1", **grid), physics)
    >>> chosen.learner.chosen_name, chosen.model.options == chosen.thresholds.options
    ('interval 8, balance', True)
    """
    learner = choose_learner(train, selection, progress=progress)
    thresholds = choose_thresholds(train, learner.config, simulate, selection, progress=progress)
    model = final_model(train, learner.config, thresholds.options)
    return Selected(learner, thresholds, model)
