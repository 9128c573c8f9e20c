"""Choosing the paper's model and its thresholds on held-out *training* towers, never on the test
set.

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
   supports (:func:`search.evaluation.tradeoff.tradeoff`, every corrected plan simulated once);
   at the flag threshold ``epsilon`` keep the setting that prevents the most failures
   (:func:`search.evaluation.tradeoff.choose`);
3. :func:`final_model`: the chosen configuration learned on every training tower, with the
   chosen thresholds stored in it (its tables need no further option).

The tools underneath: :func:`compare_learners` (many configurations) here, and the trade-off
every model kind's choice shares (:func:`~search.evaluation.tradeoff.holdout`,
:func:`~search.evaluation.tradeoff.prediction_scores`: how a model predicts held-out towers at
each flag threshold, and its log loss, no simulation needed) in
:mod:`search.evaluation.tradeoff`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, fields
from typing import Any

import pandas as pd

from search.core.errors import InputError
from search.core.options import SearchOptions
from search.evaluation.closed_loop import Simulator
from search.evaluation.tradeoff import (
    MIN_EACH,
    ThresholdChoice,
    _distinct,
    _whole_numbers,
    choose,
    enough_held_out,
    holdout,
    prediction_scores,
    tradeoff,
)
from search.paper.config import LearnConfig, default_intervals

__all__ = [
    "LearnerChoice",
    "Selected",
    "SelectionConfig",
    "choose_learner",
    "choose_thresholds",
    "compare_learners",
    "describe",
    "final_model",
    "parse_grid",
    "select",
]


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
    >>> from search.evaluation.synthetic import stacks_and_physics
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
    min_each
        The fewest held-out towers that stood, and that failed, the thresholds may be chosen
        on (0: forced; :func:`search.evaluation.tradeoff.enough_towers`).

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
    min_each: int = MIN_EACH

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
        _whole_numbers(
            self, ("drop_intervals", "supervised_candidates", "tradeoff_n", "every", "min_each")
        )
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
        """Every field, as :func:`dataclasses.asdict` gives it (``min_each`` where it is not
        the default)."""
        out = asdict(self)
        if self.min_each == MIN_EACH:
            del out["min_each"]
        return out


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
    >>> from search.evaluation.synthetic import stacks_and_physics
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
    >>> from search.evaluation.synthetic import stacks_and_physics
    >>> train, physics = stacks_and_physics(3000)
    >>> selection = SelectionConfig.for_experiment("e1", grid=parse_grid("interval:8"))
    >>> counts = {"xOff_1": 8, "yOff_1": 8, "dropOff_1": 3}
    >>> config = LearnConfig("e1", counts, discretization="interval")
    >>> choice = choose_thresholds(train, config, physics, selection)
    >>> choice.options.to_json()
    {'epsilon': 0.8, 'target': 0.8, 'min_support': 0, 'tie_break': 'first'}
    """
    from search.paper.learning import learn

    fit, held = holdout(train, selection.every)
    model, _ = learn(fit, config)
    sample = held.sort_values("sample").head(selection.tradeoff_n)
    enough_held_out(sample, selection.min_each)  # before any simulation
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
        choose(points, epsilon=eps, min_each=selection.min_each),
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
    >>> from search.evaluation.synthetic import stacks_and_physics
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
        simulator of the trade-off's corrected plans
        (:data:`search.evaluation.closed_loop.Simulator`) under their physics.
    progress
        Called with a short description before each step.

    Returns
    -------
    Selected
        The choices and the model, learned on every training tower with the chosen options.

    Examples
    --------
    >>> from search.evaluation.synthetic import stacks_and_physics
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
