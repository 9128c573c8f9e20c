"""The answer to one query: current success probability, closest success and the corrected action.

:class:`Correction` is what Algorithm 2 (predict and prevent) returns, whether it was computed
from a model or read from a lookup table, so both paths print and serialise the same way (the
paper's Table 6 row). Standard library only.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property

from search.core.options import HoldsOptions, SearchOptions
from search.paper.explain import explain_change
from search.paper.space import StateSpace

__all__ = ["Correction", "make_correction"]


@dataclass(frozen=True)
class Correction(HoldsOptions):
    """One parametrization, its prediction and (if needed) its correction.

    ``solution_state`` is ``None`` when no change is needed (the plan is not flagged by
    ``options``, :meth:`search.SearchOptions.flags`). A flagged plan is corrected to the
    closest state with ``p > target`` (target >= epsilon; the paper's rule is target =
    epsilon) whose CPT cells rest on at least ``min_support`` training rows. ``reached`` is
    False when no state within reach is such a success; the solution is then the best
    reachable state (highest p, then closest), never a silent non-answer. ``support`` is the
    training rows behind the solution's cells (None if the model records none).
    ``corrected`` holds every treatment variable (metres): changed variables sit at the middle
    of their new interval, the others keep their input value. The interval labels and the
    explanation are worded when first read: a robot that only needs ``corrected`` does not
    pay for the sentences.
    """

    goal: str
    options: SearchOptions
    input: dict[str, float]
    input_state: tuple[int, ...]
    p_current: float
    solution_state: tuple[int, ...] | None
    p_solution: float
    distance: int
    reached: bool
    corrected: dict[str, float]
    changed: tuple[str, ...]
    space: StateSpace = field(repr=False, compare=False)
    fixed: tuple[str, ...] = ()
    evidence: dict[str, str] = field(default_factory=dict)
    method: str = "exact"
    n_samples: int | None = None
    support: int | None = None

    @property
    def needs_correction(self) -> bool:
        """Whether the plan is flagged (``not p_current > epsilon``)."""
        return self.options.flags(self.p_current)

    @property
    def unreached(self) -> str | None:
        """What no reachable state met, for a flagged plan left uncorrected; else None.

        Examples
        --------
        >>> from search.paper.space import StateSpace
        >>> space = StateSpace(("xOff_1",), ((-0.03, 0.0, 0.03),), (("a", "b"),), ((-0.01, 0.01),))
        >>> opts = SearchOptions(epsilon=0.5, target=0.9, min_support=20)
        >>> c = make_correction(space, {"xOff_1": -0.01}, 0.2, (1,), 0.6, 1, False, options=opts)
        >>> c.unreached
        'P > 0.9 on at least 20 training rows'
        """
        if self.reached or not self.needs_correction:
            return None
        least = self.options.min_support
        rows = f" on at least {least} training rows" if least else ""
        return f"P > {self.options.target:g}{rows}"

    @cached_property
    def input_intervals(self) -> dict[str, str]:
        return self.space.interval_labels(self.input_state)

    @cached_property
    def solution_intervals(self) -> dict[str, str] | None:
        if self.solution_state is None:
            return None
        return self.space.interval_labels(self.solution_state)

    @cached_property
    def explanation(self) -> list[str]:
        """The human-readable sentences: why the action fails and what to change."""
        if not self.needs_correction:
            return [
                f"No correction needed: P({self.goal}) = {_fmt(self.p_current)} > {self.epsilon:g}."
            ]
        solution = self.input_state if self.solution_state is None else self.solution_state
        text = explain_change(self.space, self.input_state, solution)
        if self.reached:
            return text
        head = (
            f"No reachable state has P({self.goal}) > {self.unreached.removeprefix('P > ')}; "
            f"the best reachable one has p = {_fmt(self.p_solution)}."
        )
        return (
            [head, *text] if self.changed else [head, "No change improves on the current action."]
        )

    def table_rows(self) -> tuple[list[str], list[list[str]]]:
        """Headers and rows of the paper's Table 6 row (what ``stackfix correct`` prints)."""
        rows = []
        for n in self.input:
            sol = self.solution_intervals[n] if self.solution_intervals else self.input_intervals[n]
            mark = "*" if n in self.changed else ""
            rows.append(
                [
                    f"{n}{mark}",
                    f"{self.input[n]:g}",
                    self.input_intervals[n],
                    sol,
                    f"{self.corrected[n]:.6g}",
                ]
            )
        return ["variable", "input", "input interval", "solution interval", "corrected"], rows

    def summary(self) -> str:
        """The line under the table: the current and expected p, and how far the move went."""
        short = f", no reachable state has {self.unreached}" if self.unreached else ""
        p0, p1 = _fmt(self.p_current), _fmt(self.p_solution)
        return (
            f"current p = {p0}; expected p = {p1} "
            f"(epsilon {self.epsilon:g}, {self.distance} interval move(s){short})"
        )

    def to_json(self) -> dict:
        return {
            "goal": self.goal,
            "epsilon": self.epsilon,
            "target": self.options.target,
            "min_support": self.options.min_support,
            "support": self.support,
            "input": dict(self.input),
            "input_intervals": dict(self.input_intervals),
            "p_current": _num(self.p_current),
            "needs_correction": self.needs_correction,
            "solution_intervals": None
            if self.solution_intervals is None
            else dict(self.solution_intervals),
            "p_solution": _num(self.p_solution),
            "distance": self.distance,
            "reached": self.reached,
            "changed": list(self.changed),
            "corrected": dict(self.corrected),
            "explanation": " ".join(self.explanation),
            "fixed": list(self.fixed),
            "evidence": dict(self.evidence),
            "method": self.method,
            "n_samples": self.n_samples,
        }


def _num(x: float) -> float | None:
    # JSON has no NaN; an undefined probability (evidence impossible under the model) is null.
    return None if math.isnan(x) else x


def _fmt(p: float) -> str:
    from stackfix.values import format_p

    return format_p(p)


def make_correction(
    space: StateSpace,
    values: Mapping[str, float],
    p_current: float,
    solution: Sequence[int],
    p_solution: float,
    distance: int,
    reached: bool,
    *,
    options: SearchOptions,
    goal: str = "",
    fixed: Sequence[str] = (),
    evidence: Mapping[str, str] | None = None,
    method: str = "exact",
    n_samples: int | None = None,
    support: int | None = None,
    state: tuple[int, ...] | None = None,
) -> Correction:
    """Assemble a :class:`Correction` (Algorithm 2's lines 3-8) from a search result.

    Parameters
    ----------
    space
        The treatment state space.
    values
        The action (metres), already checked against the space's ranges.
    p_current
        Its success probability.
    solution, p_solution, distance, reached
        The closest successful state (or the best reachable one), its p, the interval moves to
        it and whether it is a success; ignored when the plan is not flagged.
    options
        The search options the answer was given with.
    goal, fixed, evidence, method, n_samples, support, state
        What the answer records: the goal's text, the variables held, the observed outcomes,
        how p was computed, the training rows of the action that will run, and the input's
        state (computed from ``values`` when None).

    Returns
    -------
    Correction
        Changed variables at the middle of their new interval, the others as given.

    Examples
    --------
    >>> from search.paper.space import StateSpace
    >>> space = StateSpace(("xOff_1",), ((-0.03, 0.0, 0.03),), (("a", "b"),), ((-0.015, 0.015),))
    >>> opts = SearchOptions()
    >>> c = make_correction(space, {"xOff_1": 0.02}, 0.3, (0,), 0.9, 1, True, options=opts)
    >>> c.changed, c.corrected
    (('xOff_1',), {'xOff_1': -0.015})
    """
    state = space.state_of(values) if state is None else state
    solution = tuple(int(k) for k in solution)
    if not options.flags(p_current):
        solution, p_solution, distance, reached = state, p_current, 0, True
    changed = tuple(n for n, a, b in zip(space.names, state, solution, strict=True) if a != b)
    corrected = {}
    for i, name in enumerate(space.names):
        # Algorithm 2, line 8: only the variables blamed for the failure move (to the middle of
        # their new interval); the others keep the robot's own continuous value.
        corrected[name] = (
            space.midpoints[i][solution[i]] if name in changed else float(values[name])
        )
    return Correction(
        goal=goal,
        options=options,
        input={n: float(values[n]) for n in space.names},
        input_state=state,
        p_current=float(p_current),
        solution_state=None if not changed else solution,
        p_solution=float(p_solution),
        distance=int(distance),
        reached=bool(reached),
        corrected=corrected,
        changed=changed,
        space=space,
        fixed=tuple(fixed),
        evidence=dict(evidence or {}),
        method=method,
        n_samples=n_samples,
        support=None if support is None else int(support),
    )
