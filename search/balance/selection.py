"""Choosing a balance model's thresholds on held-out *training* towers, never on the test set.

:func:`select_balance` (``stackfix choose --kind balance``): :func:`choose_balance_thresholds`
learns the model on the training towers not held out, scores its predictions on the held-out
ones, runs the closed loop on them for a grid of flag thresholds and targets
(:class:`BalanceSelection`, every correction simulated) and picks with :func:`least_alarms`, a
rule written before any test; then the model is learned again on every training tower with the
chosen setting stored in it.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import pandas as pd

from search.core.errors import InputError
from search.core.noise import Noise, parse_noise
from search.core.options import SearchOptions
from search.core.scene import Scene
from search.evaluation.closed_loop import Simulator
from search.evaluation.tradeoff import (
    MIN_EACH,
    Point,
    ThresholdChoice,
    _distinct,
    _whole_numbers,
    enough_held_out,
    enough_towers,
    holdout,
    prediction_scores,
    tradeoff,
)

__all__ = [
    "NOISE_EPSILONS",
    "NOISE_TARGETS",
    "TOWER_TARGETS",
    "BalanceSelected",
    "BalanceSelection",
    "HeldOut",
    "choose_balance_thresholds",
    "held_out_model",
    "least_alarms",
    "select_balance",
    "threshold_choice",
]

TOWER_TARGETS = (0.9999, 0.99999, 0.999999)
"""The further correction targets a tower's held-out choice tries."""
NOISE_EPSILONS = (0.5, 0.7, 0.8, 0.9, 0.95, 0.98, 0.99, 0.995, 0.998, 0.999)
"""The flag thresholds tried under execution noise."""
NOISE_TARGETS = (0.99, 0.995, 0.998, 0.999, 0.9995, 0.9999, 0.99999, 0.999999)
"""The correction targets tried under execution noise."""


@dataclass(frozen=True)
class BalanceSelection:
    """The held-out choice of a balance model's flag threshold and correction target.

    Parameters
    ----------
    prevented
        The share of held-out failures the choice must prevent (the goal: 0.995 for towers,
        0.999 for single stacks).
    epsilons, targets, tradeoff_n, every
        The flag thresholds and correction targets tried, and the held-out towers, as in
        :class:`SelectionConfig` (a target of None, the command line's ``eps``, is the flag
        threshold itself).
    noises
        Noise levels of the robot's hand to choose a flag threshold and target for as well
        (:class:`search.Noise`), each on the same held-out towers executed with that noise.
    noise_epsilons, noise_targets
        The grid tried under noise: under an error of millimetres a plan is answered with less
        certainty, so the flag thresholds reach higher (to 0.999) and the targets start at 0.99.
    noise_seed
        The seed of the hand's draws on the held-out towers.
    min_each
        The fewest held-out towers that stood, and that failed, a choice may rest on (0:
        forced; :func:`search.evaluation.tradeoff.enough_towers`).

    Examples
    --------
    >>> BalanceSelection.for_experiment("e1").prevented
    0.999
    >>> BalanceSelection(prevented=1.5)
    Traceback (most recent call last):
    ...
    search.core.errors.InputError: prevented must be in (0, 1], got 1.5
    """

    prevented: float = 0.995
    epsilons: tuple[float, ...] = (0.3, 0.5, 0.7, 0.8, 0.9, 0.95, 0.98, 0.99)
    targets: tuple[float, ...] = (0.9, 0.95, 0.98, 0.99, 0.995, 0.999)
    tradeoff_n: int = 10_000
    every: int = 5
    noises: tuple[Noise, ...] = ()
    noise_epsilons: tuple[float, ...] = NOISE_EPSILONS
    noise_targets: tuple[float, ...] = NOISE_TARGETS
    noise_seed: int = 0
    min_each: int = MIN_EACH

    def __post_init__(self) -> None:
        p = self.prevented
        if isinstance(p, bool) or not isinstance(p, int | float) or not 0 < p <= 1:
            msg = f"prevented must be in (0, 1], got {p!r}"
            raise InputError(msg)
        for name, option in (
            ("epsilons", "epsilon"),
            ("targets", "target"),
            ("noise_epsilons", "epsilon"),
            ("noise_targets", "target"),
        ):
            values = _distinct(name, getattr(self, name), option, allow_none=option == "target")
            object.__setattr__(self, name, values)
        _whole_numbers(self, ("tradeoff_n", "every", "min_each"))
        seed = self.noise_seed
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            msg = f"noise_seed must be an integer >= 0, got {seed!r}"
            raise InputError(msg)
        levels = tuple(parse_noise(n) if not isinstance(n, Noise) else n for n in self.noises)
        if any(n.is_zero for n in levels) or len(set(levels)) != len(levels):
            msg = "noises are distinct noise levels, each with some noise (none is the default)"
            raise InputError(msg)
        object.__setattr__(self, "noises", levels)

    @classmethod
    def for_experiment(cls, experiment: str, **changes) -> BalanceSelection:
        """The goal of each of the paper's experiments (E1 99.9%, towers 99.5% prevented).

        Towers also try targets up to 0.999999: on held-out E2 towers the failures left after
        correction kept falling with the target (at epsilon 0.8, targets 0.99, 0.999, 0.99999
        left 124, 88 and 58 of 7,123; every point is in ``benchmarks/results/e2.json``), a
        corrected tower needing a margin from the edge that a single drop does not.

        >>> BalanceSelection.for_experiment("e2").targets[-1]
        0.999999
        >>> BalanceSelection.for_experiment("e1").targets[-1]
        0.999
        """
        if experiment == "e1":
            return cls(**{"prevented": 0.999, **changes})
        return cls(**{"prevented": 0.995, "targets": (*cls.targets, *TOWER_TARGETS), **changes})

    def to_json(self) -> dict[str, Any]:
        """The grid and the goal (the noise levels and their grid only when there are any)."""
        out = asdict(self)
        if self.min_each == MIN_EACH:  # recorded where a choice was forced or made stricter
            del out["min_each"]
        if not self.noises:
            for name in ("noises", "noise_epsilons", "noise_targets", "noise_seed"):
                del out[name]
        return out

    def grid(self, noise: Noise) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The flag thresholds and targets tried for a hand of this noise."""
        if noise.is_zero:
            return self.epsilons, self.targets
        return self.noise_epsilons, self.noise_targets


def least_alarms(points: Sequence[Point], prevented: float, min_each: int = MIN_EACH) -> Point:
    """The rule that picks a balance model's setting, written before any test is run.

    Among the settings whose held-out prevention reaches ``prevented``: the fewest false
    alarms, then the fewest new failures, the lowest target. If none reaches it: the most
    failures prevented, then the fewest false alarms.

    Parameters
    ----------
    points
        The trade-off's points (:func:`tradeoff`).
    prevented
        The share of failures to prevent.
    min_each
        The fewest held-out towers that stood, and that failed, the choice may rest on.

    Returns
    -------
    Point

    Examples
    --------
    >>> pts = [Point(e, 0.99, 0, p, fa, 0.0, 0, 0, 100, 50, 1000)
    ...        for e, p, fa in ((0.5, 0.99, 0.05), (0.8, 0.996, 0.08), (0.9, 0.998, 0.12))]
    >>> least_alarms(pts, 0.995).epsilon
    0.8
    >>> least_alarms(pts, 0.999).epsilon  # none reaches it: the most prevented
    0.9
    """
    enough_towers(points, min_each)
    good = [p for p in points if p.prevented >= prevented]
    if good:
        return min(good, key=lambda p: (p.false_alarm_rate, p.new_failures, p.target))
    return max(points, key=lambda p: (p.prevented, -p.false_alarm_rate, -p.target))


@dataclass(frozen=True)
class BalanceSelected:
    """A balance model's held-out choice: the held-out scores, the trade-off, the model."""

    config: Any
    selection: BalanceSelection
    held_out: dict[str, Any]
    thresholds: ThresholdChoice
    model: Any = field(repr=False)
    noise_thresholds: tuple[ThresholdChoice, ...] = ()  # one per selection.noises

    def to_json(self) -> dict[str, Any]:
        out = {
            "config": self.config.to_json(),
            "selection": self.selection.to_json(),
            "held_out": self.held_out,
            "thresholds": self.thresholds.to_json(),
            "fingerprint": self.model.fingerprint,
        }
        if self.noise_thresholds:
            out["noise_thresholds"] = [
                {"noise": n.to_json(), **t.to_json()}
                for n, t in zip(self.selection.noises, self.noise_thresholds, strict=True)
            ]
        return out


@dataclass(frozen=True)
class HeldOut:
    """The model learned on the training towers not held out, and the held-out towers: those
    its predictions are scored on (``held``) and those its closed loop runs on (``sample``,
    the first ``tradeoff_n`` by sample index)."""

    model: Any = field(repr=False)
    report: Any = field(repr=False)
    fit: int
    held: pd.DataFrame = field(repr=False)
    sample: pd.DataFrame = field(repr=False)

    def record(self, selection: BalanceSelection) -> dict[str, Any]:
        """Rows learned from and held out, prediction scores, the parents found."""
        return {
            "fit": self.fit,
            "held_out": len(self.held),
            "scores": prediction_scores(self.model, self.held, selection.epsilons),
            "parents": {o: list(ps) for o, ps in self.report.parents.items()},
            "ntests": self.report.ntests,
        }


def held_out_model(
    train: pd.DataFrame, config, selection: BalanceSelection, progress=None
) -> HeldOut:
    """Step 1: learn the balance model on the training towers not held out (:func:`holdout`).

    Examples
    --------
    >>> from search.evaluation.synthetic import stacks_and_physics
    >>> from search.balance.config import BalanceConfig
    >>> train, _ = stacks_and_physics(3000)
    >>> h = held_out_model(train, BalanceConfig("e1"), BalanceSelection(tradeoff_n=100))
    >>> h.fit, len(h.held), len(h.sample)
    (2400, 600, 100)
    """
    from search.balance.learning import learn_balance

    step = progress or (lambda _text: None)
    fit, held = holdout(train, selection.every)
    step(f"learning the balance model on {len(fit):,} training towers")
    model, report = learn_balance(fit, config)
    sample = held.sort_values("sample").head(selection.tradeoff_n)
    return HeldOut(model, report, len(fit), held, sample)


def threshold_choice(
    model,
    sample: pd.DataFrame,
    selection: BalanceSelection,
    simulate: Simulator,
    noise: Noise | None = None,
    progress: Callable[[str], None] | None = None,
) -> ThresholdChoice:
    """Step 2: the closed loop on the held-out ``sample`` for the grid of flag thresholds and
    targets (every correction simulated; under ``noise`` every plan executed with it, the
    policy answering under it) and the setting :func:`least_alarms` picks.

    Examples
    --------
    >>> from search.evaluation.synthetic import stacks_and_physics
    >>> from search.balance.config import BalanceConfig
    >>> train, physics = stacks_and_physics(3000)
    >>> grid = BalanceSelection(prevented=0.95, epsilons=(0.5, 0.8), targets=(0.9,),
    ...                         tradeoff_n=300, noise_epsilons=(0.9,), noise_targets=(0.99,))
    >>> h = held_out_model(train, BalanceConfig("e1"), grid)
    >>> threshold_choice(h.model, h.sample, grid, physics).chosen.target
    0.9
    >>> under = threshold_choice(h.model, h.sample, grid, physics, noise=Noise(xy=0.002))
    >>> under.chosen.epsilon, under.chosen.target
    (0.9, 0.99)
    """
    noise = noise or Noise()
    if noise.is_zero:  # refused before any simulation when the towers are too few
        enough_held_out(sample, selection.min_each)
    epsilons, targets = selection.grid(noise)
    points = tradeoff(
        model,
        sample,
        simulate,
        epsilons=list(epsilons),
        targets=list(targets),
        progress=progress,
        noise=noise,
        noise_seed=selection.noise_seed,
    )
    chosen = least_alarms(points, selection.prevented, selection.min_each)
    under = "" if noise.is_zero else f", every plan executed with noise {noise.label()}"
    goal = f"{100 * selection.prevented:g}% of the held-out failures{under}"
    rule = (
        f"the fewest false alarms among the settings that prevent at least {goal}, then the "
        "fewest new failures, the lowest target"
        if chosen.prevented >= selection.prevented
        else f"no setting prevents {goal}: the one that prevents the most, then the fewest "
        "false alarms"
    )
    return ThresholdChoice(
        rule,
        len(sample),
        tuple(points),
        chosen,
    )


def choose_balance_thresholds(
    train: pd.DataFrame,
    config,
    selection: BalanceSelection,
    simulate: Simulator,
    progress: Callable[[str], None] | None = None,
) -> tuple[dict[str, Any], ThresholdChoice]:
    """A balance model's steps 1-2 without noise: :func:`held_out_model` and
    :func:`threshold_choice`.

    Parameters
    ----------
    train
        Every training tower (with ``sample``).
    config
        The :class:`search.BalanceConfig`.
    selection
        The goal and the grid (:class:`BalanceSelection`).
    simulate
        The simulator of corrected plans.
    progress
        Called with a short description before each step.

    Returns
    -------
    (dict, ThresholdChoice)
        The held-out record (rows learned from and held out, prediction scores, the parents
        found) and the trade-off with the setting chosen.

    Examples
    --------
    >>> from search.evaluation.synthetic import stacks_and_physics
    >>> from search.balance.config import BalanceConfig
    >>> train, physics = stacks_and_physics(3000)
    >>> grid = BalanceSelection(prevented=0.95, epsilons=(0.5, 0.8), targets=(0.9,))
    >>> held, choice = choose_balance_thresholds(train, BalanceConfig("e1"), grid, physics)
    >>> held["fit"], held["held_out"], choice.chosen.target
    (2400, 600, 0.9)
    """
    h = held_out_model(train, config, selection, progress)
    thresholds = threshold_choice(h.model, h.sample, selection, simulate, None, progress)
    return h.record(selection), thresholds


def select_balance(
    train: pd.DataFrame,
    config,
    selection: BalanceSelection,
    simulate: Simulator,
    progress: Callable[[str], None] | None = None,
) -> BalanceSelected:
    """The balance model's recipe: :func:`choose_balance_thresholds`, then the model learned
    again on every training tower with the setting chosen stored in it.

    Parameters
    ----------
    train, config, selection, simulate, progress
        As :func:`choose_balance_thresholds`.

    Returns
    -------
    BalanceSelected

    Examples
    --------
    >>> from search.evaluation.synthetic import stacks_and_physics
    >>> from search.balance.config import BalanceConfig
    >>> train, physics = stacks_and_physics(3000)
    >>> grid = BalanceSelection(prevented=0.95, epsilons=(0.5, 0.8), targets=(0.9,))
    >>> chosen = select_balance(train, BalanceConfig("e1"), grid, physics)
    >>> chosen.model.options.target, chosen.model.meta["n_rows"]
    (0.9, 3000)
    """
    from search.balance.learning import learn_balance

    step = progress or (lambda _text: None)
    h = held_out_model(train, config, selection, progress)
    thresholds = threshold_choice(h.model, h.sample, selection, simulate, None, progress)
    under = []
    for noise in selection.noises:
        step(f"the held-out closed loop under execution noise {noise.label()}")
        under.append(threshold_choice(h.model, h.sample, selection, simulate, noise, progress))
    c = thresholds.chosen
    step(f"learning the balance model on every one of {len(train):,} training towers")
    physics = getattr(simulate, "physics", None)  # a data set's: the cubes it was made with
    scene = Scene.from_json(physics.to_dict()) if physics is not None else None
    final, _ = learn_balance(
        train, config, options=SearchOptions(epsilon=c.epsilon, target=c.target), scene=scene
    )
    for noise, choice in zip(selection.noises, under, strict=True):
        o = choice.chosen
        final = final.with_noise_options(SearchOptions(o.epsilon, o.target, noise=noise))
    return BalanceSelected(config, selection, h.record(selection), thresholds, final, tuple(under))
