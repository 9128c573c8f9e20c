"""What a balance model answers: :class:`BalanceAnswer` for one action, :class:`BalanceAnswers`
for many (the :class:`search.core.protocol.Answer` and :class:`search.core.protocol.Answers` of
a balance model)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from search.balance.wording import explain
from search.core.options import HoldsOptions, SearchOptions
from stackfix.values import format_p

__all__ = ["BalanceAnswer", "BalanceAnswers"]


@dataclass(frozen=True)
class BalanceAnswers:
    """Answers for many actions at once (as :class:`search.TableAnswers`): ``p``, ``needs``
    (flagged), ``reached`` (the correction meets the target), ``changed`` (rows x treatments),
    ``corrected`` (name -> values), ``p_solution`` and ``support`` (-1: not recorded)."""

    p: np.ndarray
    needs: np.ndarray
    reached: np.ndarray
    changed: np.ndarray
    corrected: dict[str, np.ndarray]
    names: tuple[str, ...]
    p_solution: np.ndarray
    support: np.ndarray

    @property
    def any_changed(self) -> np.ndarray:
        return self.changed.any(axis=1)


@dataclass(frozen=True)
class BalanceAnswer(HoldsOptions):
    """One action, its prediction and (if flagged) its correction.

    The explanation and the weakest cause are worded when first read: a robot that needs only
    ``corrected`` does not pay for the sentences.
    """

    goal: str
    options: SearchOptions
    input: dict[str, float]
    p_current: float
    p_solution: float
    reached: bool
    corrected: dict[str, float]
    changed: tuple[str, ...]
    fixed: tuple[str, ...] = ()
    evidence: dict[str, str] = field(default_factory=dict)
    model: Any = field(default=None, repr=False, compare=False)

    @cached_property
    def weakest(self) -> dict[str, Any]:
        """The balance cause most likely to fail (see :meth:`BalanceModel.weakest_cause`);
        under noise, the edge most likely to be crossed
        (:func:`search.balance.why.weakest_edge`)."""
        last = self.model.check_evidence(self.evidence)
        if self.noise.is_zero:
            from search.balance.why import weakest_cause

            return weakest_cause(self.model, self.input, last)
        from search.balance.why import weakest_edge

        return weakest_edge(self.model, self.input, last, self.noise, self.fixed)

    @cached_property
    def p_without_noise(self) -> float:
        """P(goal) of the action executed exactly as planned."""
        if self.noise.is_zero:
            return self.p_current
        return self.model.p(self.input, self.evidence or None)

    @cached_property
    def explanation(self) -> list[str]:
        """Why the plan fails (its weakest level) and what the correction moves, in words."""
        lines = explain(
            self.model,
            self.input,
            self.corrected,
            self.changed,
            self.weakest if self.needs_correction else {},
            self.p_current,
            self.p_solution,
            self.needs_correction,
            self.epsilon,
            self.noise,
            self.p_without_noise if self.needs_correction else self.p_current,
        )
        if self.needs_correction and not self.reached:
            lines.append(
                f"No move within the ranges reaches P({self.model.goal.variable}) > "
                f"{self.target:g}; this is the likeliest plan found."
            )
        return lines

    @property
    def needs_correction(self) -> bool:
        """Whether the plan is flagged (:meth:`search.SearchOptions.flags`)."""
        return bool(self.options.flags(self.p_current))

    @property
    def moved_m(self) -> float:
        """How far the correction moves the action (Euclidean, metres)."""
        return math.sqrt(sum((self.corrected[n] - self.input[n]) ** 2 for n in self.input))

    def table_rows(self) -> tuple[list[str], list[list[str]]]:
        """Headers and rows of what ``stackfix correct`` prints."""
        rows = [
            [
                f"{n}{'*' if n in self.changed else ''}",
                f"{self.input[n]:g}",
                f"{1000 * (self.corrected[n] - self.input[n]):+.2f}",
                f"{self.corrected[n]:.6g}",
            ]
            for n in self.input
        ]
        return ["variable", "input", "move (mm)", "corrected"], rows

    def summary(self) -> str:
        short = "" if self.reached or not self.needs_correction else ", target not reached"
        under = "" if self.noise.is_zero else f", under noise {self.noise.label()}"
        return (
            f"current p = {format_p(self.p_current)}; expected p = {format_p(self.p_solution)} "
            f"(epsilon {self.epsilon:g}, target {self.target:g}{under}, moved "
            f"{1000 * self.moved_m:.1f} mm{short})"
        )

    def to_json(self) -> dict[str, Any]:
        return {
            "goal": self.goal,
            "epsilon": self.epsilon,
            "target": self.target,
            "input": self.input,
            "p_current": self.p_current,
            "needs_correction": self.needs_correction,
            "p_solution": self.p_solution,
            "reached": self.reached,
            "corrected": self.corrected,
            "changed": list(self.changed),
            "moved_m": self.moved_m,
            "weakest": self.weakest,
            "explanation": " ".join(self.explanation),
            "fixed": list(self.fixed),
            "evidence": self.evidence,
        } | (
            {}
            if self.noise.is_zero
            else {"noise": self.noise.to_json(), "p_without_noise": self.p_without_noise}
        )
