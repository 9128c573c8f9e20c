"""One query interface over correction models and lookup tables.

A *source* answers queries about actions: a :class:`search.CorrectionModel` (computes), a
:class:`search.BalanceModel` (computes from the action itself) or a :class:`search.LookupTable`
(reads what was computed for one model and one set of options). Each implements
:class:`search.core.protocol.Source`; nothing outside these classes asks which one it holds.

* ``space``, ``goal``, ``fingerprint``, ``options``, ``kind``: what the source answers about;
* ``p_of(states)``: P(goal) of many states at once;
* ``table(...)``: the lookup table that answers given fixed variables, evidence and options (a
  model builds it, a table is itself when they are its own);
* ``answers(values)``: :meth:`search.LookupTable.lookup` for many actions at once
  (:class:`search.core.protocol.Answers`);
* ``check(query)``, ``predict(state, query)``, ``correct(values, query)``: one action, with
  the :class:`Query` options (a table refuses options other than its own); ``correct`` gives
  an :class:`search.core.protocol.Answer`.

:func:`predict`, :func:`correct`, :func:`explanation` and :func:`correct_many` are the query engine
that ``stackfix predict/correct/explain`` print; the flag rule is
:meth:`search.SearchOptions.flags`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from search.core.actions import as_evidence, as_names
from search.core.errors import InputError
from search.core.noise import Noise
from search.core.options import SearchOptions, TieBreak
from search.core.scene import Scene
from stackfix.values import format_p
from stackfix.variables import treatment_of

if TYPE_CHECKING:
    from search.core.protocol import Answer

__all__ = [
    "METHODS",
    "Prediction",
    "Query",
    "correct",
    "correct_many",
    "domain_notes",
    "explanation",
    "predict",
]

#: How a query's p is computed: exactly (the vectorised grid), or by logic sampling (a model).
METHODS = ("exact", "logic")


@dataclass(frozen=True)
class Query:
    """What a query asks beyond the action: options, held variables, evidence, method.

    Options left at None are the source's own (a model's chosen options; a table's).

    Parameters
    ----------
    epsilon, target, min_support, tie_break
        The search options (:class:`search.SearchOptions`) to answer with.
    fixed
        Treatment variables that may not change (cubes already placed).
    evidence
        Observed outcomes, e.g. ``{"onTop_1": "1"}``.
    method
        ``"exact"`` (the vectorised grid) or ``"logic"`` (logic sampling, needs a model).
    samples, seed
        Logic sampling: forward samples per query and the generator's seed.
    clip
        Move a value outside its variable's range to the range's nearest end (else refuse).
    noise
        The robot's execution noise (:class:`search.Noise`, or its text ``"xy=2mm,drop=1mm"``):
        P(goal) is the expectation over the executed action, and a correction reaches its
        target under it. None or zero: the action is executed exactly.
    scene
        The cubes of the tower (:class:`search.Scene`; None: the source's own). A balance
        model answers any cube size in the cube's own units, and any height read from the
        action's names.
    force
        Answer a tower the source was measured to answer wrongly (outside its domain:
        :meth:`search.core.protocol.Source.outside`) instead of refusing it.

    Examples
    --------
    >>> Query(epsilon=0.6).options(SearchOptions()).target
    0.6
    >>> Query(method="magic")
    Traceback (most recent call last):
    ...
    search.core.errors.InputError: unknown method 'magic'; known: ['exact', 'logic']
    """

    epsilon: float | None = None
    target: float | None = None
    min_support: int | None = None
    tie_break: TieBreak | str | None = None
    fixed: tuple[str, ...] = ()
    evidence: Mapping[str, str] = field(default_factory=dict)
    method: str = "exact"
    samples: int = 100_000
    seed: int = 0
    clip: bool = False
    noise: Noise | str | None = None
    scene: Scene | None = None
    force: bool = False

    def __post_init__(self) -> None:
        for name in ("epsilon", "target", "min_support", "tie_break", "noise"):
            value = getattr(self, name)
            if value is not None and not isinstance(value, Noise | TieBreak):  # made checked
                object.__setattr__(self, name, SearchOptions.check(name, value))
        if self.method not in METHODS:
            msg = f"unknown method {self.method!r}; known: {list(METHODS)}"
            raise InputError(msg)
        if self.scene is not None and not isinstance(self.scene, Scene):
            object.__setattr__(self, "scene", Scene.from_json(self.scene))
        object.__setattr__(self, "fixed", as_names(self.fixed, "fixed variable"))
        object.__setattr__(self, "evidence", as_evidence(self.evidence))

    def options(self, base: SearchOptions) -> SearchOptions:
        """``base`` with this query's options in place of its own (checked when the query was
        made, not again)."""
        return base._merged(self.overrides())  # checked when the query was made

    def overrides(self) -> dict[str, Any]:
        """The options this query sets (for :func:`search.build_table` and friends)."""
        names = ("epsilon", "target", "min_support", "tie_break", "noise")
        return {n: getattr(self, n) for n in names if getattr(self, n) is not None}


@dataclass(frozen=True)
class Prediction:
    """P(goal) of one action, its intervals and how p was computed."""

    goal: str
    method: str
    input: dict[str, float]
    input_intervals: dict[str, str]
    p: float
    evidence: dict[str, str]
    sampling: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """The record ``stackfix predict --json`` prints (an undefined p is null)."""
        out = {
            "input": self.input,
            "input_intervals": self.input_intervals,
            "method": self.method,
            "goal": self.goal,
            "p": None if math.isnan(self.p) else self.p,
        }
        if "n_samples" in self.sampling:
            out |= {"p": self.p, "n_samples": self.sampling["n_samples"]}
            out |= {k: self.sampling[k] for k in ("n_accepted", "standard_error")}
        if "noise" in self.sampling:  # under execution noise, the exact plan's p beside it
            out |= {k: self.sampling[k] for k in ("noise", "p_without_noise")}
        return out | {"evidence": self.evidence}


def _bound(source, query: Query, names=None):
    """The source that answers this query: for the tower the action's names describe and the
    query's scene (a balance model transfers, :meth:`search.BalanceModel.at`; another source
    answers for its own, and refuses a scene other than the paper's cubes), checked; a tower
    outside its domain that it was measured to answer wrongly refused unless forced."""
    if not query.force:
        refused = [text for text, no in source.outside(names, query.scene, query.noise) if no]
        if refused:
            raise InputError(refused[0])
    source = source.at(names, query.scene)
    source.check(query)
    return source


def _names(values) -> list[str] | None:
    return list(values) if isinstance(values, Mapping) else None


def domain_notes(source, values, query: Query | None = None) -> list[str]:
    """What a query is outside of in where ``source`` was checked, in words (empty inside;
    :meth:`search.core.protocol.Source.outside`).

    Parameters
    ----------
    source
        A model or a table.
    values
        The action (treatment -> value), or a frame of actions (its columns name the tower).
    query
        The query's scene and noise (:class:`Query`).

    Returns
    -------
    list of str
        One sentence per thing the answer is outside of.

    Examples
    --------
    >>> from search.balance.synthetic import physics_model
    >>> plan = {f"{t}_{k}": 0.0 for k in (1, 2) for t in ("xOff", "yOff")}
    >>> plan |= {"dropOff_1": 0.01, "dropOff_2": 0.01}
    >>> domain_notes(physics_model(1), plan)[0][:40]
    'this model was checked on a single cube,'
    """
    query = query or Query()
    names = _names(values) if not hasattr(values, "columns") else list(values.columns)
    names = [n for n in names or () if treatment_of(str(n))] or None
    return [text for text, _ in source.outside(names, query.scene, query.noise)]


def predict(source, values: Mapping[str, object], query: Query | None = None) -> Prediction:
    """P(goal) of one action under a model or a table.

    Parameters
    ----------
    source, values
        As :func:`correct`.
    query
        The query's evidence, method and clipping count (a prediction changes nothing).

    Returns
    -------
    Prediction

    Examples
    --------
    >>> from search.paper.synthetic import E1_SIZES, random_model
    >>> model = random_model(1, E1_SIZES, seed=11)  # or a table, or a balance model
    >>> pred = predict(model, {"xOff_1": 0.0, "yOff_1": 0.0, "dropOff_1": 0.01})
    >>> pred.input_intervals["xOff_1"], round(pred.p, 3)
    ('(-0.006,0.006]', 0.55)
    """
    query = query or Query()
    source = _bound(source, query, _names(values))
    space = source.space
    vals = space.parse_values(values, query.clip)
    state = space.state_of(vals)
    rec = source.predict(state, query)
    return Prediction(
        goal=str(source.goal),
        method=query.method,
        input=vals,
        input_intervals=space.interval_labels(state),
        p=rec["p"],
        evidence=rec["evidence"],
        sampling={k: v for k, v in rec.items() if k not in ("p", "evidence")},
    )


def correct(source, values: Mapping[str, object], query: Query | None = None) -> Answer:
    """Predict and prevent one action (Algorithm 2) with a model or a table.

    Parameters
    ----------
    source
        A :class:`search.CorrectionModel`, a :class:`search.BalanceModel` or a
        :class:`search.LookupTable` (:class:`search.core.protocol.Source`).
    values
        Every treatment variable -> its value in metres (text is parsed).
    query
        Options, fixed variables, evidence, method, clipping (:class:`Query`).

    Returns
    -------
    Answer
        The action, its p, the solution's p and the corrected action
        (:class:`search.core.protocol.Answer`: a :class:`search.Correction` from a table model
        or its table, a :class:`search.BalanceAnswer` from a balance model).

    Examples
    --------
    >>> from search.paper.synthetic import E1_SIZES, random_model
    >>> paper = random_model(1, E1_SIZES, seed=11)
    >>> c = correct(paper, {"xOff_1": 0.0, "yOff_1": 0.0, "dropOff_1": 0.01})
    >>> c.needs_correction, c.changed, round(c.p_current, 3), round(c.p_solution, 3)
    (True, ('xOff_1',), 0.55, 0.916)
    """
    query = query or Query()
    return _bound(source, query, _names(values)).correct(values, query)


def explanation(source, values: Mapping[str, object], query: Query | None = None) -> dict[str, Any]:
    """The contrastive explanation of one action (what ``stackfix explain`` prints).

    A plan the model predicts to succeed has no contrast to draw: its explanation says so.

    Parameters
    ----------
    source, values, query
        As :func:`correct`.

    Returns
    -------
    dict
        The action, its intervals and p, the solution's intervals and p, the changed
        variables and the explanation.

    Examples
    --------
    >>> from search.paper.synthetic import E1_SIZES, random_model
    >>> model = random_model(1, E1_SIZES, seed=11)
    >>> explanation(model, {"xOff_1": 0.0, "yOff_1": 0.0, "dropOff_1": 0.01})["explanation"][:38]
    'The first cube was stacked too far to '
    """
    c = correct(source, values, query)
    keys = (
        "input",
        "input_intervals",
        "p_current",
        "solution_intervals",
        "p_solution",
        "changed",
        "explanation",
    )
    obj = {k: v for k, v in c.to_json().items() if k in keys}
    notes = domain_notes(source, values, query)
    if notes:
        obj["notes"] = notes
    if not c.needs_correction:
        p = format_p(c.p_current)
        obj["explanation"] = (
            f"The model expected this action to succeed (P({c.goal}) = {p} > {c.epsilon:g}); "
            "it cannot explain the failure."
            if not notes
            else f"P({c.goal}) = {p} > {c.epsilon:g}, but {notes[0]}: the model has no "
            "evidence that this action succeeds."
        )
    return obj


def correct_many(source, frame, query: Query | None = None):
    """Correct many actions at once (:func:`search.core.frames.correct_frame` on the source's
    table).

    A model builds the table of the query's options first; logic sampling takes one action.

    Parameters
    ----------
    source, query
        As :func:`correct`.
    frame
        The actions: every treatment column (metres) and optionally ``sample``.

    Returns
    -------
    pandas.DataFrame
        ``sample``, the corrected treatments, ``p_current``, ``p_solution``, ``changed`` and
        ``reached`` (the input of ``python -m mjxstack.rollout --params``).

    Examples
    --------
    >>> import pandas as pd
    >>> from search.paper.synthetic import E1_SIZES, random_model
    >>> frame = pd.DataFrame({"xOff_1": [0.0, 0.025], "yOff_1": [0.0, 0.0], "dropOff_1": 0.01})
    >>> paper = random_model(1, E1_SIZES, seed=11)
    >>> correct_many(paper, frame)["changed"].tolist()
    ['xOff_1', '']
    """
    from search.core.frames import correct_frame

    query = query or Query()
    if query.method != "exact":
        msg = "batch correction reads exact answers; --method logic takes one action"
        raise InputError(msg)
    names = [c for c in getattr(frame, "columns", ()) if treatment_of(str(c))]
    bound = _bound(source, query, names)
    table = bound.policy(bound.query_options(query), fixed=query.fixed, evidence=query.evidence)
    return correct_frame(table, frame, query.clip)
