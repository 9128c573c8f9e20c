"""What every source of answers provides, written once: :class:`Source`, :class:`Answer` and
:class:`Answers`.

A *source* is a correction model or a lookup table: :class:`search.CorrectionModel` and its
:class:`search.LookupTable` (the paper's discrete network, :mod:`search.paper`), and
:class:`search.BalanceModel` with its :class:`search.BalancePolicy` (:mod:`search.balance`).
The query engine (:mod:`search.core.query`), the closed loop (:mod:`search.evaluation`) and the
command line ask a source for answers through these protocols only; nothing outside the model
families asks which one it holds.

* :class:`Answer`: one action's prediction and, if flagged, its correction
  (:class:`search.Correction`, :class:`search.BalanceAnswer`);
* :class:`Answers`: many actions at once, numpy arrays over rows
  (:class:`search.TableAnswers`, :class:`search.BalanceAnswers`).

These are :class:`typing.Protocol` classes: they describe, they are not base classes (nothing
inherits from them), and importing this module loads nothing beyond the standard library.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    from search.core.options import SearchOptions
    from search.core.query import Query

__all__ = ["Answer", "Answers", "Source"]


class Answer(Protocol):
    """One action, its prediction and (if flagged) its correction.

    Attributes
    ----------
    goal : str
        The goal as text, e.g. ``"onTop_3 = 1"``.
    epsilon : float
        The flag threshold the answer was given at.
    input : dict of str to float
        The action as given (every treatment variable, metres), checked against its ranges.
    p_current : float
        P(goal) of the action (NaN where the evidence is impossible under the model).
    p_solution : float
        P(goal) of the action that will run: the correction of a flagged plan, else the plan.
    reached : bool
        Whether that action meets the correction target (``p > target``,
        :meth:`search.SearchOptions.reaches`); a flagged plan that no correction within reach
        meets is answered with the best one found, never with silence.
    corrected : dict of str to float
        Every treatment variable (metres) of the action that will run.
    changed : tuple of str
        The treatment variables the correction moves (empty when none is needed).
    fixed : tuple of str
        The treatment variables that were held (cubes already placed).
    evidence : dict of str to str
        The observed outcomes the answer was given with, e.g. ``{"onTop_1": "1"}``.
    needs_correction : bool
        Whether the plan is flagged (:meth:`search.SearchOptions.flags` of ``p_current``).
    explanation : list of str
        Why the plan fails and what the correction changes, in sentences (worded when first
        read: a robot that needs only ``corrected`` does not pay for them).
    """

    goal: str
    input: dict[str, float]
    p_current: float
    p_solution: float
    reached: bool
    corrected: dict[str, float]
    changed: tuple[str, ...]
    fixed: tuple[str, ...]
    evidence: dict[str, str]

    @property
    def epsilon(self) -> float: ...

    @property
    def needs_correction(self) -> bool: ...

    @property
    def explanation(self) -> list[str]: ...

    def table_rows(self) -> tuple[list[str], list[list[str]]]:
        """The headers and rows of what ``stackfix correct`` prints: one row per treatment."""
        ...

    def summary(self) -> str:
        """The line under that table: the current and expected p, and how far the move went."""
        ...

    def to_json(self) -> dict[str, Any]:
        """The record ``stackfix correct --json`` prints (an undefined p is null)."""
        ...


class Answers(Protocol):
    """The answers for ``n`` actions at once, as numpy arrays over rows.

    Attributes
    ----------
    p : numpy.ndarray
        ``(n,)`` float: P(goal) of each action (NaN where undefined).
    needs : numpy.ndarray
        ``(n,)`` bool: flagged (:meth:`search.SearchOptions.flags` of ``p``).
    reached : numpy.ndarray
        ``(n,)`` bool: the action that will run meets the target (a plan not flagged does).
    changed : numpy.ndarray
        ``(n, len(names))`` bool: which treatment variables the correction moves.
    corrected : dict of str to numpy.ndarray
        Every treatment variable -> ``(n,)`` float, the actions that will run (metres).
    names : tuple of str
        The treatment variables, in the order of ``changed``'s columns.
    p_solution : numpy.ndarray
        ``(n,)`` float: P(goal) of the actions that will run.
    support : numpy.ndarray
        ``(n,)`` int: the training rows behind the CPT cells of the actions that will run
        (-1 where the model records none; a balance model records none).
    any_changed : numpy.ndarray
        ``(n,)`` bool: the rows whose plan the correction changes.
    """

    p: Any
    needs: Any
    reached: Any
    changed: Any
    corrected: dict[str, Any]
    names: tuple[str, ...]
    p_solution: Any
    support: Any

    @property
    def any_changed(self) -> Any: ...


class Source(Protocol):
    """What every model and lookup table answers (see the module docstring).

    Attributes
    ----------
    kind : str
        What the source is: ``"model"`` (the paper's network), ``"balance"`` or ``"table"``
        (:mod:`search.kinds` names the model kinds).
    space
        The treatments it answers about: their names and ranges, and how an action maps to a
        *state* (interval indices for a table model, the action itself for a balance model).
    goal
        The goal (:class:`search.Goal`).
    fingerprint : str
        SHA-256 of what the answers depend on; a table carries its model's.
    options : SearchOptions
        The search options it answers with unless a query gives others.
    """

    kind: str
    space: Any
    goal: Any
    fingerprint: str
    options: SearchOptions

    def p_of(self, states, evidence: Mapping[str, str] | None = None):
        """P(goal) of many states at once (``space.states_of``), given the evidence."""
        ...

    def policy(
        self, options=None, *, fixed=None, evidence=None, build=None, progress=None,
        observation=None,
    ):  # fmt: skip
        """What answers many actions with these options (a :class:`search.SearchOptions`;
        None: the source's own), fixed variables and evidence: for the paper's model its
        lookup table (built with ``build``, reporting to ``progress``; a table is itself), for
        a balance model a :class:`search.BalancePolicy`. ``observation``: the error of the
        camera the fixed treatments were seen through (a source that answers for exact values
        refuses one)."""
        ...

    def at(self, names=None, scene=None) -> Source:
        """This source for the tower whose treatments are ``names`` and the cubes of ``scene``
        (a balance model transfers; a source that answers for its own tower and cubes is
        itself there, and refuses other cubes)."""
        ...

    def options_for(self, noise) -> SearchOptions:
        """The options it answers with under the robot's execution ``noise`` by default (a
        source that answers for the exact action only refuses any noise)."""
        ...

    def query_options(self, query: Query) -> SearchOptions:
        """The options one query answers with: the query's in place of the source's."""
        ...

    def answers(self, values, clip: bool = False, *, fixed=None, evidence=None) -> Answers:
        """The :class:`Answers` for many actions (every treatment -> an array, metres)."""
        ...

    def check(self, query: Query) -> None:
        """Refuse a query this source cannot answer (an :class:`search.InputError` or a
        :class:`search.FingerprintError` saying why)."""
        ...

    def predict(self, state, query: Query) -> dict[str, Any]:
        """P(goal) of one state: ``{"p": ..., "evidence": ...}`` (and, sampled, its counts)."""
        ...

    def correct(self, values: Mapping[str, object], query: Query) -> Answer:
        """Predict and prevent one action with the query's options (:class:`Answer`)."""
        ...

    def outside(self, names=None, scene=None, noise=None) -> list[tuple[str, bool]]:
        """What a query of the tower ``names`` with the cubes of ``scene`` and the hand's
        ``noise`` is outside of in where this source was checked: ``(words, refused)`` per
        thing (a refused one is answered only when forced)."""
        ...

    def with_table(self, table) -> Source:
        """This source answering from ``table`` (refused where it has no tables)."""
        ...
