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

from search.explain import explain_change
from search.space import StateSpace

__all__ = ["Correction", "make_correction"]


@dataclass(frozen=True)
class Correction:
    """One parametrization, its prediction and (if needed) its correction.

    ``solution_state`` is ``None`` when no change is needed (``p_current > epsilon``).
    A plan that needs a change is corrected to the closest state with ``p > target`` (target
    >= epsilon; the paper's rule is target = epsilon) whose CPT cells rest on at least
    ``min_support`` training rows. ``reached`` is False when no state within reach is such a
    success; the solution is then the best reachable state (highest p, then closest), never a
    silent non-answer. ``support`` is the training rows behind the solution's cells (None if
    the model records none).
    ``corrected`` holds every treatment variable (metres): changed variables sit at the middle
    of their new interval, the others keep their input value.
    The interval labels and the explanation are worded when first read: a robot that only
    needs ``corrected`` does not pay for the sentences.
    """

    goal: str
    epsilon: float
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
    target: float | None = None
    min_support: int = 0
    support: int | None = None

    @property
    def needs_correction(self) -> bool:
        return not self.p_current > self.epsilon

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
        bar = self.epsilon if self.target is None else self.target
        rows = f" on at least {self.min_support} training rows" if self.min_support else ""
        head = (
            f"No reachable state has P({self.goal}) > {bar:g}{rows}; the best reachable one "
            f"has p = {_fmt(self.p_solution)}."
        )
        return (
            [head, *text] if self.changed else [head, "No change improves on the current action."]
        )

    def to_json(self) -> dict:
        return {
            "goal": self.goal,
            "epsilon": self.epsilon,
            "target": self.epsilon if self.target is None else self.target,
            "min_support": self.min_support,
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
    return "undefined" if math.isnan(p) else f"{p:.3f}"


def make_correction(
    space: StateSpace,
    values: Mapping[str, float],
    p_current: float,
    solution: Sequence[int],
    p_solution: float,
    distance: int,
    reached: bool,
    *,
    epsilon: float,
    goal: str,
    fixed: Sequence[str] = (),
    evidence: Mapping[str, str] | None = None,
    method: str = "exact",
    n_samples: int | None = None,
    target: float | None = None,
    min_support: int = 0,
    support: int | None = None,
    state: tuple[int, ...] | None = None,
) -> Correction:
    """Assemble a :class:`Correction` (Algorithm 2's lines 3-8) from a search result.

    ``solution`` is the closest successful state (or the best reachable one); it equals the
    input state when nothing needs to change.
    """
    state = space.state_of(values) if state is None else state
    solution = tuple(int(k) for k in solution)
    ok = p_current > epsilon
    if ok:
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
        epsilon=float(epsilon),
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
        target=None if target is None else float(target),
        min_support=int(min_support),
        support=None if support is None else int(support),
    )
